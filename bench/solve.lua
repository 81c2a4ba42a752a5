-- wrk script for POST /v1/solve (bench/load.sh).
-- VARY=1 (env): a different speed on every request (4000..4110 rpm, no two alike), so the
-- cache, when on, can only warm-start; otherwise the same body every time (exact cache hits).
local vary = os.getenv("VARY") == "1"
local fixed = '{"speed_rpm": 4055.0, "model": {"defect": {}}}'
local n = 0
local thread_id = 0
local counter = 1

setup = function(thread)
  thread:set("thread_id", counter)
  counter = counter + 1
end

init = function(args)
  thread_id = tonumber(thread_id) or 0
end

request = function()
  local body = fixed
  if vary then
    n = n + 1
    -- 1e-4 rpm steps, threads interleaved: distinct speeds for the first 1.1 million requests.
    local rpm = 4000.0 + ((n * 16 + thread_id) % 1100000) * 1e-4
    body = string.format('{"speed_rpm": %.4f, "model": {"defect": {}}}', rpm)
  end
  return wrk.format("POST", "/v1/solve", {["Content-Type"] = "application/json"}, body)
end

-- Count non-200 answers (wrk's own summary lumps them with 3xx).
local bad = 0
response = function(status, headers, body)
  if status ~= 200 then
    bad = bad + 1
  end
end
