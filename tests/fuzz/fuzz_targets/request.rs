#![no_main]
//! Request bodies through the REST decoder and every operation's validation.
//!
//! Byte 0 selects the request type; the rest is the JSON body. Besides libFuzzer's byte-level
//! mutations, the custom mutator below edits a body that parses as JSON structurally — a
//! number replaced by an edge value, a value by another type or a known enum word, a known
//! field inserted, a member deleted, an array grown — so most inputs stay well-formed JSON and
//! reach validation.
#[path = "../harness.rs"]
mod harness;

use serde_json::{json, Value};

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::request(data));

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const NUMBERS: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    3.0,
    4.0,
    8.0,
    33.0,
    34.0,
    63.0,
    64.0,
    65.0,
    128.0,
    129.0,
    1000.0,
    1001.0,
    20001.0,
    65536.0,
    65537.0,
    100000.0,
    100001.0,
    1e-15,
    1e-16,
    1e-12,
    1e-2,
    0.011,
    1e-3,
    1e-6,
    2e-6,
    1e-4,
    0.1,
    1.5707963267948966,
    3.141592653589793,
    4.71238898038469,
    100.0,
    101.0,
    1e6,
    1e8,
    1e12,
    1e14,
    1e15,
    1e300,
    -1e300,
    5e-324,
    2.2250738585072014e-308,
    9007199254740993.0,
    1.8446744073709552e19,
    4294967296.0,
    20.0,
    16384.0,
    400000.0,
];

const WORDS: &[&str] = &[
    "hb",
    "rk",
    "shooting",
    "up",
    "down",
    "up_down",
    "hann",
    "flat_top",
    "rectangular",
    "steady",
    "rest",
    "outer",
    "inner",
    "",
    "HB",
    "nan",
    "1e3",
];

/// A field name to insert: one of the requests' own ([`harness::FIELDS`]), or one none has.
fn key(rng: &mut Rng) -> &'static str {
    let i = rng.below(harness::FIELDS.len() + 1);
    harness::FIELDS.get(i).copied().unwrap_or("unknown_field")
}

fn number(rng: &mut Rng) -> Value {
    let v = NUMBERS[rng.below(NUMBERS.len())];
    if v.fract() == 0.0 && v.abs() < 1.8e19 && rng.below(2) == 0 {
        if v >= 0.0 {
            json!(v as u64)
        } else {
            json!(v as i64)
        }
    } else {
        json!(v)
    }
}

fn random_value(rng: &mut Rng, depth: usize) -> Value {
    match rng.below(if depth > 2 { 5 } else { 8 }) {
        0 | 1 => number(rng),
        2 => json!(WORDS[rng.below(WORDS.len())]),
        3 => json!(rng.below(2) == 0),
        4 => Value::Null,
        5 => {
            let n = rng.below(6);
            Value::Array((0..n).map(|_| number(rng)).collect())
        }
        6 => {
            let mut m = serde_json::Map::new();
            for _ in 0..rng.below(3) {
                m.insert(
                    key(rng).into(),
                    random_value(rng, depth + 1),
                );
            }
            Value::Object(m)
        }
        _ => json!({ "load_n": number(rng), "displacement_m": number(rng) }),
    }
}

fn pointers(v: &Value, here: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                pointers(
                    c,
                    format!("{here}/{}", k.replace('~', "~0").replace('/', "~1")),
                    out,
                )
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                pointers(c, format!("{here}/{i}"), out)
            }
        }
        _ => {}
    }
    out.push(here);
}

fn mutate_json(v: &mut Value, rng: &mut Rng) {
    let mut ptrs = Vec::new();
    pointers(v, String::new(), &mut ptrs);
    let p = ptrs[rng.below(ptrs.len())].clone();
    let op = rng.below(7);
    if op == 3 && !p.is_empty() {
        // Delete this member or element.
        let (parent, last) = p.rsplit_once('/').unwrap_or(("", ""));
        let last = last.replace("~1", "/").replace("~0", "~");
        match v.pointer_mut(parent) {
            Some(Value::Object(m)) => {
                m.remove(&last);
            }
            Some(Value::Array(a)) => {
                if let Ok(i) = last.parse::<usize>() {
                    if i < a.len() {
                        a.remove(i);
                    }
                }
            }
            _ => {}
        }
        return;
    }
    let Some(node) = v.pointer_mut(&p) else {
        return;
    };
    match (op, &mut *node) {
        (0, _) => *node = number(rng),
        (1, _) => *node = random_value(rng, 0),
        (2, Value::Object(m)) => {
            m.insert(key(rng).into(), random_value(rng, 1));
        }
        (2, Value::Array(a)) => {
            let e = a.last().cloned().unwrap_or_else(|| number(rng));
            for _ in 0..1 + rng.below(16) {
                a.push(e.clone());
            }
        }
        (4, Value::Number(n)) => {
            let x = n.as_f64().unwrap_or(0.0);
            let y = match rng.below(5) {
                0 => x * 10.0,
                1 => -x,
                2 => x + 1.0,
                3 => x - 1.0,
                _ => x / 10.0,
            };
            if let Some(n) = serde_json::Number::from_f64(y) {
                *node = Value::Number(n);
            }
        }
        (5, Value::Array(a)) if a.len() > 1 => {
            a.truncate(rng.below(a.len()));
        }
        _ => *node = random_value(rng, 0),
    }
}

libfuzzer_sys::fuzz_mutator!(|data: &mut [u8], size: usize, max_size: usize, seed: u32| {
    let mut rng = Rng(u64::from(seed) | 1 << 40);
    if size < 2 || rng.below(4) == 0 {
        return libfuzzer_sys::fuzzer_mutate(data, size, max_size);
    }
    let Ok(mut v) = serde_json::from_slice::<Value>(&data[1..size]) else {
        return libfuzzer_sys::fuzzer_mutate(data, size, max_size);
    };
    if rng.below(16) == 0 {
        data[0] = data[0].wrapping_add(1 + rng.below(8) as u8);
    }
    for _ in 0..1 + rng.below(3) {
        mutate_json(&mut v, &mut rng);
    }
    let out = serde_json::to_vec(&v).unwrap_or_default();
    if out.is_empty() || out.len() + 1 > max_size {
        return libfuzzer_sys::fuzzer_mutate(data, size, max_size);
    }
    data[1..=out.len()].copy_from_slice(&out);
    out.len() + 1
});
