//! The `bearing` CLI against a running `bearing-server` (REST): the same answers as `--local`,
//! server errors as one line with the field, `health` for the container's HEALTHCHECK.

use std::net::TcpListener;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

struct Server {
    child: Child,
    url: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start() -> Server {
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let child = Command::new(env!("CARGO_BIN_EXE_bearing-server"))
        .args(["--listen", &format!("127.0.0.1:{port}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let url = format!("http://127.0.0.1:{port}");
    // The guard kills and reaps the child on every path, the panic below included.
    let server = Server { child, url };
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
    let list = format!("{},{}", a.url, b.url);
    let two = lines(&bearing(
        &[&["sweep", "--server", &list, "--split", "2"][..], &args[..]].concat(),
    ));
    assert_eq!(one.len(), 14);
    assert_eq!(two.len(), one.len());
    for (p, q) in one.iter().zip(&two).take(13) {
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
