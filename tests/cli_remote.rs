//! The `bearing` CLI against a running `bearing-server`, over REST (`http://`) and gRPC
//! (`grpc://`, the same port): the same answers as `--local`, server errors as one line with
//! the field, `health` for the container's HEALTHCHECK.

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

struct Server {
    child: Child,
    /// `http://127.0.0.1:PORT` (REST).
    url: String,
    /// `grpc://127.0.0.1:PORT` (gRPC, the same listener).
    grpc: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start() -> Server {
    start_with(&[])
}

/// A server with extra flags (e.g. `--no-cache`), on a port it binds itself (`--listen
/// 127.0.0.1:0`), read from its first log line: a port picked here and freed before the server
/// binds it can meanwhile become the source port of another test's client connection (one CI
/// run lost a server so: "the server did not come up").
fn start_with(flags: &[&str]) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_bearing-server"))
        .args(["--listen", "127.0.0.1:0", "--log-format", "json"])
        .args(flags)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut log = BufReader::new(child.stdout.take().unwrap()).lines();
    let addr = log.by_ref().map_while(|l| l.ok()).find_map(|l| {
        let v: serde_json::Value = serde_json::from_str(&l).ok()?;
        v["addr"].as_str().map(str::to_owned)
    });
    // Keep reading the log, so the server never blocks on a full pipe.
    std::thread::spawn(move || log.for_each(drop));
    // The guard kills and reaps the child on every path, the panic below included.
    let mut server = Server {
        child,
        url: String::new(),
        grpc: String::new(),
    };
    let addr = addr.expect("the server logs the address it listens on");
    server.url = format!("http://{addr}");
    server.grpc = format!("grpc://{addr}");
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(20) {
        if bearing(&["health", "--server", &server.url])
            .status
            .success()
        {
            return server;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("the server did not come up");
}

fn bearing(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bearing"))
        .args(args)
        .output()
        .unwrap()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn remote_answers_equal_local_ones() {
    let s = start();
    let remote = json(&bearing(&[
        "solve", "--server", &s.url, "--rpm", "4055", "--defect", "--json",
    ]));
    let local = json(&bearing(&[
        "solve", "--local", "--rpm", "4055", "--defect", "--json",
    ]));
    assert_eq!(remote["coefficients"], local["coefficients"]);
    assert_eq!(remote["converged"], true);
    let r = json(&bearing(&[
        "fit-damping",
        "--server",
        &s.url,
        "tests/data/free_decay.csv",
        "--json",
    ]));
    let l = json(&bearing(&[
        "fit-damping",
        "--local",
        "tests/data/free_decay.csv",
        "--json",
    ]));
    assert_eq!(r, l);
}

#[test]
fn server_errors_are_one_line_with_the_field() {
    let s = start();
    let o = bearing(&["solve", "--server", &s.url, "--rpm=-4"]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains("speed_rpm") && e.contains("HTTP 400"), "{e}");
    // Nobody listening: health fails with a non-zero exit.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let o = bearing(&[
        "health",
        "--server",
        &format!("http://127.0.0.1:{port}"),
        "--timeout-ms",
        "300",
    ]);
    assert!(!o.status.success());
}

fn lines(o: &Output) -> Vec<serde_json::Value> {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Issue 6: a sweep split over two servers (a round-robin list, as a gateway would spread it)
/// equals the single-server sweep: same speeds in order, same orbits to 1e-8 (the second chunk
/// starts cold at its first speed; Newton's tolerance 1e-12 leaves differences far below).
#[test]
fn split_sweep_over_two_servers_equals_one_sweep() {
    let (a, b) = (start(), start());
    let args = ["--from", "2000", "--to", "2600", "--step", "50", "--json"];
    let one = lines(&bearing(
        &[&["sweep", "--server", &a.url][..], &args[..]].concat(),
    ));
    assert_eq!(one.len(), 14);
    // The same split over gRPC (grpc:// lists) and over REST.
    for list in [
        format!("{},{}", a.url, b.url),
        format!("{},{}", a.grpc, b.grpc),
    ] {
        let two = lines(&bearing(
            &[&["sweep", "--server", &list, "--split", "2"][..], &args[..]].concat(),
        ));
        same_sweep(&one, &two);
    }
}

/// A multi-base model's sweep does not split: its line resonances (against each line's median
/// over the pass) and RMS jumps belong to the whole pass, so chunks merged would lose or invent
/// them. Refused before any server is called (the URL here serves nothing).
#[test]
fn split_sweep_of_a_multi_base_model_is_refused() {
    let o = bearing(&[
        "sweep",
        "--server",
        "http://127.0.0.1:9,http://127.0.0.1:9",
        "--split",
        "2",
        "--defect",
        "inner",
        "--unbalance",
        "2.6e-4",
        "--from",
        "1000",
        "--to",
        "1100",
        "--step",
        "10",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("multi-base model") && err.contains("drop --split"),
        "{err}"
    );
}

fn same_sweep(one: &[serde_json::Value], two: &[serde_json::Value]) {
    assert_eq!(two.len(), one.len());
    for (p, q) in one.iter().zip(two).take(13) {
        assert_eq!(p["speed_rpm"], q["speed_rpm"]);
        for d in ["x", "y"] {
            for part in ["cos", "sin"] {
                let (u, v) = (
                    p["coefficients"][d][part].as_array().unwrap(),
                    q["coefficients"][d][part].as_array().unwrap(),
                );
                for (x, y) in u.iter().zip(v) {
                    assert!(
                        (x.as_f64().unwrap() - y.as_f64().unwrap()).abs() < 1e-8,
                        "{} rpm",
                        p["speed_rpm"]
                    );
                }
            }
        }
    }
    assert_eq!(two[13]["summary"]["points"], 13);
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bearing-cli-remote-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// `bearing ARGS…` twice, once with `--server URL` and once with `--local` (inserted after the
/// subcommand): the two runs, both asserted successful.
fn remote_and_local(url: &str, args: &[&str]) -> (Output, Output) {
    let with = |target: &[&str]| {
        let o = bearing(&[&args[..1], target, &args[1..]].concat());
        assert!(
            o.status.success(),
            "{args:?} {target:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o
    };
    (with(&["--server", url]), with(&["--local"]))
}

/// Every JSON document of an output: one pretty-printed document, or NDJSON lines.
fn documents(o: &Output) -> Vec<serde_json::Value> {
    let text = String::from_utf8_lossy(&o.stdout);
    match serde_json::from_str(&text) {
        Ok(v) => vec![v],
        Err(_) => text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect(),
    }
}

/// Each subcommand through `url` answers exactly what `--local` answers: JSON, tables and CSV
/// files. Exact, not to a tolerance: the server runs the same service layer on the same
/// machine, IEEE arithmetic without fast-math is deterministic, JSON floats round-trip
/// (serde_json `float_roundtrip`) and proto doubles are the same 64 bits; the server runs with
/// `--no-cache`, so no warm start changes Newton's path (with the cache a repeat would differ
/// in `warm_start` and, warm-started, in the last bits).
fn each_subcommand_equals_local(url: &str) {
    let o = bearing(&["health", "--server", url]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A signal for the signal spectrum: x, y of a short local simulation.
    let sim = bearing(&[
        "simulate",
        "--local",
        "--rpm",
        "4055",
        "--defect",
        "--duration",
        "0.25",
    ]);
    assert!(sim.status.success());
    let xy: Vec<String> = std::iter::once("x,y".to_string())
        .chain(
            String::from_utf8_lossy(&sim.stdout)
                .lines()
                .skip(1)
                .map(|l| {
                    let f: Vec<&str> = l.split(',').collect();
                    format!("{},{}", f[1], f[2])
                }),
        )
        .collect();
    let tag = url.split("://").next().unwrap();
    let signal = tmp(&format!("signal-{tag}.csv"));
    std::fs::write(&signal, xy.join("\n")).unwrap();
    let signal = signal.to_str().unwrap();
    let json_cases: [&[&str]; 12] = [
        &[
            "solve",
            "--rpm",
            "4055",
            "--defect",
            "--stability",
            "--json",
        ],
        &["solve", "--rpm", "2345", "--method", "shooting", "--json"],
        &[
            "sweep",
            "--from",
            "2300",
            "--to",
            "2400",
            "--step",
            "50",
            "--direction",
            "up_down",
            "--json",
        ],
        &["spectrum", "--rpm", "4055", "--defect", "--json"],
        // The other stream (read by the same NDJSON / gRPC stream readers as the sweep).
        &[
            "bifurcation",
            "--from",
            "4000",
            "--to",
            "4100",
            "--step",
            "50",
            "--points",
            "8",
            "--defect",
            "--json",
        ],
        &[
            "spectrum",
            "--rpm",
            "4055",
            "--signal",
            signal,
            "--sample-rate",
            "16384",
            "--json",
        ],
        &["compare", "--rpm", "4055", "--json"],
        &[
            "resonance",
            "--from",
            "2200",
            "--to",
            "2500",
            "--step",
            "50",
            "--json",
        ],
        &[
            "simulate",
            "--rpm",
            "4055",
            "--defect",
            "--duration",
            "0.05",
            "--json",
        ],
        &["frequencies", "--rpm", "4055", "--defect", "--json"],
        &[
            "fit-stiffness",
            "tests/data/load_test.csv",
            "--fit-clearance",
            "--json",
        ],
        &["fit-damping", "tests/data/free_decay.csv", "--json"],
    ];
    for args in json_cases {
        let (r, l) = remote_and_local(url, args);
        let (r, l) = (documents(&r), documents(&l));
        assert!(!r.is_empty());
        assert_eq!(r, l, "{url} {args:?}");
    }
    // The readable tables too, byte for byte.
    let table_cases: [&[&str]; 6] = [
        &["solve", "--rpm", "4055", "--defect"],
        &["spectrum", "--rpm", "4055", "--defect"],
        &["compare", "--rpm", "4055"],
        &[
            "resonance",
            "--from",
            "2200",
            "--to",
            "2500",
            "--step",
            "50",
        ],
        &["frequencies", "--rpm", "4055"],
        &["fit-damping", "tests/data/free_decay.csv"],
    ];
    for args in table_cases {
        let (r, l) = remote_and_local(url, args);
        assert_eq!(
            String::from_utf8_lossy(&r.stdout),
            String::from_utf8_lossy(&l.stdout),
            "{url} {args:?}"
        );
    }
    // CSV files: a header with units and one row per point / per frequency, equal to local.
    let csv_pair = |args: &[&str], name: &str| -> (String, String) {
        let (r, l) = (
            tmp(&format!("{name}-{tag}-remote.csv")),
            tmp(&format!("{name}-{tag}-local.csv")),
        );
        for (target, path) in [(&["--server", url][..], &r), (&["--local"][..], &l)] {
            let p = path.to_str().unwrap();
            let o = bearing(&[&args[..1], target, &args[1..], &["--csv", p]].concat());
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        (
            std::fs::read_to_string(r).unwrap(),
            std::fs::read_to_string(l).unwrap(),
        )
    };
    let (r, l) = csv_pair(
        &["sweep", "--from", "2300", "--to", "2400", "--step", "50"],
        "sweep",
    );
    assert_eq!(r, l);
    let rows: Vec<&str> = r.lines().collect();
    assert!(
        rows[0].starts_with("speed_rpm,pass,converged,stable") && rows[0].contains("amp_y2_delta0")
    );
    assert_eq!(rows.len(), 1 + 3, "{r}");
    assert!(rows[1].starts_with("2300,up,true,") && rows[3].starts_with("2400,up,true,"));
    let (r, l) = csv_pair(&["spectrum", "--rpm", "4055", "--defect"], "spectrum");
    assert_eq!(r, l);
    let rows: Vec<&str> = r.lines().collect();
    assert_eq!(rows[0], "frequency_hz,amp_x_delta0,amp_y_delta0,label");
    // The line spectrum: one row per harmonic k·VC, k = 1..8 (the default K).
    assert_eq!(rows.len(), 1 + 8, "{r}");
    assert!(
        rows[1].ends_with(",VC/BPFO") && rows[2].ends_with(",2VC/2BPFO"),
        "{r}"
    );
    let (r, l) = csv_pair(
        &[
            "spectrum",
            "--rpm",
            "4055",
            "--signal",
            signal,
            "--sample-rate",
            "16384",
        ],
        "signal",
    );
    assert_eq!(r, l);
    assert!(r.starts_with("frequency_hz,amp_x_signal,amp_y_signal,label\n"));
    // 0.25 s at 16384 Hz: 4096 samples, bins 0..=2048 at 4 Hz.
    assert_eq!(r.lines().count(), 1 + 2049);
    assert!(r.lines().any(|l| l.ends_with(",VC/BPFO")), "{r}");
    // The progress bar is fed by the stream: in a pipe only with --progress (plain lines).
    let sweep = [
        "sweep", "--server", url, "--from", "2300", "--to", "2400", "--step", "50",
    ];
    let o = bearing(&[&sweep[..], &["--progress"]].concat());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && e.contains("/3 points"), "{e}");
    let o = bearing(&sweep);
    assert!(o.status.success() && o.stderr.is_empty());
    // simulate's CSV (to stdout without --csv).
    let (r, l) = remote_and_local(
        url,
        &[
            "simulate",
            "--rpm",
            "4055",
            "--defect",
            "--duration",
            "0.05",
        ],
    );
    assert_eq!(r.stdout, l.stdout);
    assert!(String::from_utf8_lossy(&r.stdout).starts_with("time_s,x_m,y_m\n"));
}

#[test]
fn every_subcommand_over_rest_equals_local() {
    let s = start_with(&["--no-cache"]);
    each_subcommand_equals_local(&s.url);
}

#[test]
fn every_subcommand_over_grpc_equals_local() {
    let s = start_with(&["--no-cache"]);
    each_subcommand_equals_local(&s.grpc);
}

/// One line on stderr and exit 1.
fn one_line_error(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(e.lines().count(), 1, "{e}");
    e
}

#[test]
fn grpc_errors_are_one_line_with_the_field_and_the_code() {
    let s = start();
    let model = tmp("two-balls.json");
    std::fs::write(&model, r#"{"bearing": {"balls": 2}}"#).unwrap();
    let model = model.to_str().unwrap();
    for args in [
        &["solve", "--rpm", "4055", "--model", model][..],
        &[
            "sweep", "--from", "2300", "--to", "2400", "--step", "50", "--model", model,
        ][..],
        &["compare", "--rpm", "4055", "--model", model][..],
    ] {
        let e = one_line_error(&bearing(
            &[&args[..1], &["--server", &s.grpc], &args[1..]].concat(),
        ));
        assert!(
            e.contains("model.bearing.balls: must be in 3..=64, got 2")
                && e.contains("(gRPC INVALID_ARGUMENT)"),
            "{e}"
        );
    }
    // The field named once, not twice (the status message carries it too).
    let e = one_line_error(&bearing(&["solve", "--server", &s.grpc, "--rpm=-4"]));
    assert!(
        e.contains("speed_rpm") && e.contains("INVALID_ARGUMENT"),
        "{e}"
    );
    assert_eq!(e.matches("speed_rpm").count(), 1, "{e}");
    // The simulate duration's limit.
    let e = one_line_error(&bearing(&[
        "simulate",
        "--server",
        &s.grpc,
        "--rpm",
        "4055",
        "--duration",
        "25",
    ]));
    assert!(
        e.contains("duration_s") && e.contains("INVALID_ARGUMENT"),
        "{e}"
    );
    // Unsupported schemes and malformed gRPC URLs say what is accepted.
    for url in [
        "ftp://127.0.0.1:1",
        "127.0.0.1:8080",
        "grpc://127.0.0.1:1/v1",
    ] {
        let e = one_line_error(&bearing(&["solve", "--server", url, "--rpm", "4055"]));
        assert!(e.contains("grpc://HOST:PORT"), "{url}: {e}");
    }
    // health over gRPC: up, then nobody listening.
    let o = bearing(&["health", "--server", &s.grpc]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("serving (grpc.health.v1)"));
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dead = format!("grpc://127.0.0.1:{port}");
    one_line_error(&bearing(&[
        "health",
        "--server",
        &dead,
        "--timeout-ms",
        "300",
    ]));
    one_line_error(&bearing(&["solve", "--server", &dead, "--rpm", "4055"]));
}

/// A simulate reply beyond tonic's default 4 MiB receive limit (20 s at 20 kHz: 400 001
/// samples, about 20 MB of JSON, some 9.6 MB of proto) arrives whole over gRPC.
#[test]
fn a_long_simulate_over_grpc_exceeds_the_default_message_limit() {
    let s = start();
    let o = bearing(&[
        "simulate",
        "--server",
        &s.grpc,
        "--rpm",
        "4055",
        "--duration",
        "20",
        "--sample-rate",
        "20000",
        "--json",
    ]);
    let v = json(&o);
    let n = v["time_s"].as_array().unwrap().len();
    assert!(n >= 400_000, "{n}");
    assert_eq!(v["x_m"].as_array().unwrap().len(), n);
}

/// The README's two commands against a server, as printed there, and the plots drawn from a
/// remote answer (REST and gRPC) byte-identical to the ones drawn from the local answer: the
/// same wire types reach the same rendering code.
#[test]
fn readme_commands_and_remote_plots() {
    let s = start_with(&["--no-cache"]);
    let (csv, svg, png) = (
        tmp("readme_s.csv"),
        tmp("readme_s.svg"),
        tmp("readme_p.png"),
    );
    let o = bearing(&[
        "sweep",
        "--server",
        &s.url,
        "--from",
        "2000",
        "--to",
        "2600",
        "--step",
        "50",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert!(rows[0].starts_with("speed_rpm,"), "{}", rows[0]);
    assert_eq!(
        rows.len(),
        1 + 13,
        "a header and one row per speed 2000..=2600 step 50"
    );
    let s_svg = std::fs::read_to_string(&svg).unwrap();
    assert!(s_svg.starts_with("<svg") && s_svg.contains("shaft speed [rpm]"));
    // The README's spectrum command, as PNG over REST; compare over gRPC as SVG and PNG.
    let cases = [
        (
            s.url.as_str(),
            vec!["spectrum", "--rpm", "4055", "--defect"],
            png,
        ),
        (
            s.grpc.as_str(),
            vec!["compare", "--rpm", "4055"],
            tmp("cmp.svg"),
        ),
        (
            s.grpc.as_str(),
            vec!["compare", "--rpm", "4055"],
            tmp("cmp.png"),
        ),
    ];
    for (url, args, path) in cases {
        let local = path.with_extension(format!(
            "local.{}",
            path.extension().unwrap().to_str().unwrap()
        ));
        // `bearing SUBCOMMAND TARGET… ARGS… --plot FILE`, asserted successful.
        let draw = |target: &[&str], file: &PathBuf| {
            let plot = ["--plot", file.to_str().unwrap()];
            let o = bearing(&[&args[..1], target, &args[1..], &plot].concat());
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        };
        draw(&["--server", url], &path);
        draw(&["--local"], &local);
        let drawn = std::fs::read(&path).unwrap();
        if path.extension().unwrap() == "png" {
            assert_eq!(&drawn[..8], b"\x89PNG\r\n\x1a\n");
        }
        assert!(
            drawn == std::fs::read(&local).unwrap(),
            "{args:?} {path:?}: remote and local drawings differ"
        );
    }
}
