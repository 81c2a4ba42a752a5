//! The `bearing` CLI in `--local` mode (issues 2 and 3): each subcommand run as a user would.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bearing(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bearing"))
        .args(args)
        .output()
        .expect("run bearing")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bearing-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn solve_json_and_table() {
    let o = bearing(&[
        "solve",
        "--local",
        "--rpm",
        "4055",
        "--defect",
        "--json",
        "--stability",
        "--repeat",
        "3",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["converged"], true);
    assert_eq!(v["coefficients"]["y"]["cos"].as_array().unwrap().len(), 8);
    assert!((v["fundamental_hz"].as_f64().unwrap() - 208.08).abs() < 0.01);
    assert_eq!(v["stability"]["stable"], true);
    assert_eq!(v["timing"]["runs"], 3);
    let o = bearing(&["solve", "--local", "--rpm", "2345"]);
    let out = stdout(&o);
    assert!(
        out.contains("Y(t) = -7.6033") && out.contains("0.9693"),
        "{out}"
    );
}

#[test]
fn bad_input_is_one_clear_line_and_exit_1() {
    let o = bearing(&["solve", "--local", "--rpm=-5"]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("speed_rpm") && e.contains("[1, 100000] rpm"),
        "{e}"
    );
    let o = bearing(&[
        "solve",
        "--local",
        "--rpm",
        "4055",
        "--harmonics",
        "8",
        "--samples",
        "20",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("samples"));
}

#[test]
fn sweep_csv_and_ndjson() {
    let csv = tmp("s.csv");
    let o = bearing(&[
        "sweep",
        "--local",
        "--from",
        "2300",
        "--to",
        "2400",
        "--step",
        "50",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout(&o).contains("superharmonic"));
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4, "{text}");
    assert!(
        lines[0].starts_with("speed_rpm,pass,converged,stable")
            && lines[0].contains("amp_y2_delta0")
    );
    let o = bearing(&[
        "sweep",
        "--local",
        "--from",
        "2300",
        "--to",
        "2400",
        "--step",
        "50",
        "--direction",
        "up_down",
        "--json",
    ]);
    let out = stdout(&o);
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 7);
    assert_eq!(lines[0]["direction"], "up");
    assert_eq!(lines[5]["direction"], "down");
    assert_eq!(lines[6]["summary"]["points"], 6);
}

/// A sweep whose points differ in their harmonics (the defective 6312 doubles its period near
/// 3075 rpm: K = 8 of VC, then 16 of VC/2) writes one CSV whose every row has the header's
/// columns, the narrower rows left empty, and says each row's period.
#[test]
fn sweep_csv_with_a_period_doubling() {
    let csv = tmp("p2.csv");
    let o = bearing(&[
        "sweep",
        "--local",
        "--model",
        "outer",
        "--from",
        "3060",
        "--to",
        "3090",
        "--step",
        "10",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header = r.headers().unwrap().clone();
    let period = header
        .iter()
        .position(|h| h == "period")
        .expect("a period column");
    assert!(header.iter().any(|h| h == "amp_x16_delta0"), "{header:?}");
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 4, "{text}");
    let periods: Vec<&str> = rows.iter().map(|x| &x[period]).collect();
    assert!(
        periods.contains(&"1") && periods.contains(&"2"),
        "{periods:?}"
    );
    for row in &rows {
        assert_eq!(row.len(), header.len());
    }
}

#[test]
fn spectrum_compare_frequencies_simulate() {
    let o = bearing(&["spectrum", "--local", "--rpm", "4055", "--defect"]);
    let out = stdout(&o);
    assert!(
        out.contains("VC/BPFO") && out.contains("2VC/2BPFO"),
        "{out}"
    );
    let o = bearing(&["compare", "--local", "--rpm", "4055", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["y"]["second"]["ratio"].as_f64().unwrap() > 10.0);
    let o = bearing(&["frequencies", "--rpm", "4055", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["vc_hz"], v["bpfo_hz"]);
    // A simulated signal through the signal spectrum: its peaks sit on VC and 2VC.
    let sim = tmp("sim.csv");
    let o = bearing(&[
        "simulate",
        "--local",
        "--rpm",
        "4055",
        "--defect",
        "--duration",
        "0.5",
        "--csv",
        sim.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&sim).unwrap();
    assert_eq!(text.lines().count(), 1 + 8192);
    let xy: String = std::iter::once("x,y".to_string())
        .chain(text.lines().skip(1).map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{}", f[1], f[2])
        }))
        .collect::<Vec<_>>()
        .join("\n");
    let sig = tmp("sig.csv");
    std::fs::write(&sig, xy).unwrap();
    let o = bearing(&[
        "spectrum",
        "--local",
        "--rpm",
        "4055",
        "--signal",
        sig.to_str().unwrap(),
        "--sample-rate",
        "16384",
        "--window",
        "flat_top",
    ]);
    let out = stdout(&o);
    assert!(
        out.contains("signal spectrum") && out.contains("VC/BPFO") && out.contains("2VC/2BPFO"),
        "{out}"
    );
}

/// `spectrum --csv`: a header with the units, one row per frequency of the spectrum arrays,
/// the peak labels on their rows; `frequencies` with and without `--local`.
#[test]
fn spectrum_csv_and_local_frequencies() {
    let csv = tmp("spectrum.csv");
    let o = bearing(&[
        "spectrum",
        "--local",
        "--rpm",
        "4055",
        "--defect",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "frequency_hz,amp_x_delta0,amp_y_delta0,label");
    let f = v["frequency_hz"].as_array().unwrap();
    assert_eq!(rows.len(), 1 + f.len());
    for (i, row) in rows[1..].iter().enumerate() {
        let c: Vec<&str> = row.split(',').collect();
        assert_eq!(c.len(), 4, "{row}");
        // Shortest round-trip text: the CSV holds the JSON's numbers exactly.
        assert_eq!(c[0].parse::<f64>().unwrap(), f[i].as_f64().unwrap());
        assert_eq!(c[1].parse::<f64>().unwrap(), v["x"][i].as_f64().unwrap());
        assert_eq!(c[2].parse::<f64>().unwrap(), v["y"][i].as_f64().unwrap());
        let k = i + 1;
        let label = if k == 1 {
            "VC/BPFO".to_string()
        } else {
            format!("{k}VC/{k}BPFO")
        };
        assert_eq!(c[3], label, "{row}");
    }
    // `frequencies` runs in-process without a target, and with --local the same.
    let a = bearing(&["frequencies", "--rpm", "4055", "--json"]);
    let b = bearing(&["frequencies", "--local", "--rpm", "4055", "--json"]);
    assert!(a.status.success() && b.status.success());
    assert_eq!(a.stdout, b.stdout);
    let o = bearing(&["frequencies", "--local", "--rpm=-1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("speed_rpm"));
}

#[test]
fn fits_from_csv_and_bad_rows() {
    // E21 data from K_c = 7.26e9, clearance 2 µm, W_r = 431.49 N, θs = π/4 (noise-free).
    let (kc, d0, wr, ts) = (7.26e9f64, 1e-6f64, 431.49f64, std::f64::consts::FRAC_PI_4);
    let mut text = String::from("load_n,displacement_m\n");
    for i in 3..=12 {
        let dr = d0 + 10e-6 + 2e-6 * i as f64;
        let g =
            2.0 * (dr * ts.cos() - d0).max(0.0).powf(1.5) * ts.cos() + (dr - d0).max(0.0).powf(1.5);
        let f = 2.0 * kc * g - wr;
        text.push_str(&format!("{f},{dr}\n"));
    }
    let f = tmp("load.csv");
    std::fs::write(&f, &text).unwrap();
    let o = bearing(&[
        "fit-stiffness",
        "--local",
        f.to_str().unwrap(),
        "--rotor-weight",
        "431.49",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let fit = v["contact_stiffness_n_per_m1_5"].as_f64().unwrap();
    assert!((fit / kc - 1.0).abs() < 1e-6, "{fit}");
    std::fs::write(&f, "load_n,displacement_m\n100,1e-6\n200,oops\n").unwrap();
    let o = bearing(&["fit-stiffness", "--local", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("line 3"));
    // A free decay with c = 200 N·s/m on M = 22 kg.
    let (m, c, wn) = (22.0f64, 200.0f64, 2.0 * std::f64::consts::PI * 150.0);
    let s = c / (2.0 * m);
    let wd = (wn * wn - s * s).sqrt();
    let mut text = String::from("time_s,displacement_m\n");
    for i in 0..8192 {
        let t = i as f64 / 16384.0;
        text.push_str(&format!("{t},{}\n", 1e-5 * (-s * t).exp() * (wd * t).cos()));
    }
    let f = tmp("decay.csv");
    std::fs::write(&f, &text).unwrap();
    let o = bearing(&["fit-damping", "--local", f.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let fit = v["damping_n_s_per_m"].as_f64().unwrap();
    assert!((fit / c - 1.0).abs() < 0.02, "{fit}");
}

#[test]
fn plots_are_svg_with_axis_labels() {
    let s = tmp("s.svg");
    let o = bearing(&[
        "sweep",
        "--local",
        "--from",
        "2000",
        "--to",
        "2600",
        "--step",
        "50",
        "--plot",
        s.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(&s).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(
        svg.contains("shaft speed [rpm]") && svg.contains("y2 2345 rpm (up)"),
        "labels missing"
    );
    let p = tmp("p.svg");
    let o = bearing(&[
        "spectrum",
        "--local",
        "--rpm",
        "4055",
        "--defect",
        "--plot",
        p.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let svg = std::fs::read_to_string(&p).unwrap();
    assert!(svg.contains("frequency [Hz]") && svg.contains("2VC/2BPFO"));
    let o = bearing(&[
        "spectrum",
        "--local",
        "--rpm",
        "4055",
        "--plot",
        tmp("p.pdf").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--plot"));
}

/// `bearing attractor` and `bearing bifurcation` (issue 12): the study's defect at 1310 rpm is
/// period 2 (tests/engine_attractor.rs checks it against Newton on the twice-iterated map);
/// a short diagram prints one line per speed and the summary, writes its CSV (one row per
/// speed) and both plots (PNG signature, SVG with the axis labels).
#[test]
fn attractor_and_bifurcation_commands() {
    let o = bearing(&[
        "attractor",
        "--local",
        "--rpm",
        "1310",
        "--defect",
        "--json",
        "--multistart",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["class"], "period-p");
    assert_eq!(v["period"], 2);
    assert!(!v["attractors"].as_array().unwrap().is_empty());
    let png = tmp("attractor.png");
    let o = bearing(&[
        "attractor",
        "--local",
        "--rpm",
        "1310",
        "--defect",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout(&o).starts_with("1310.0 rpm: period-p, p = 2"),
        "{}",
        stdout(&o)
    );
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");

    // 1310–1330 rpm: period 2 at every speed also under 1e-12 relative changes of the defect
    // span. From 1300 rpm the diagram's first speed ends on the period-2 orbit or on a chaotic
    // transient (λ1 ≈ 34 1/s) depending on the last bits of the integration, so a range
    // starting there tests round-off, not the command.
    let (csv, svg) = (tmp("bifurcation.csv"), tmp("bifurcation.svg"));
    let o = bearing(&[
        "bifurcation",
        "--local",
        "--from",
        "1310",
        "--to",
        "1330",
        "--step",
        "10",
        "--defect",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = stdout(&o);
    assert_eq!(
        out.lines().filter(|l| l.starts_with("up")).count(),
        3,
        "{out}"
    );
    assert!(out.contains("3 speeds: 3 periodic"), "{out}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 4, "{rows}");
    assert!(
        rows.lines()
            .nth(1)
            .unwrap()
            .starts_with("1310,up,period-p,2,"),
        "{rows}"
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("shaft speed [rpm]") && text.contains("period-p (up)"));
    // Bad input: one line naming the field, exit 1.
    let o = bearing(&[
        "bifurcation",
        "--local",
        "--from",
        "1000",
        "--to",
        "100000",
        "--step",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with("error: step_rpm:"), "{err}");
}

/// The excitation flags (issue 11): `--defect inner|ball` (repeatable, per-defect values),
/// `--unbalance`; the model JSON they build is what the API takes, and a multi-base model is
/// answered by the RK line fit with labelled lines (table and JSON).
#[test]
fn excitation_flags_build_the_model() {
    let o = bearing(&[
        "solve",
        "--local",
        "--rpm",
        "4055",
        "--defect",
        "inner",
        "--unbalance",
        "2.6e-4",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["method"], "hb");
    let bases: Vec<&str> = v["bases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap())
        .collect();
    assert_eq!(bases, ["VC", "1X"]);
    let labels: Vec<&str> = v["lines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["label"].as_str().unwrap())
        .collect();
    for want in ["1X", "BPFI", "BPFI−1X", "BPFI+1X", "VC/BPFO"] {
        assert!(labels.contains(&want), "{want} missing from {labels:?}");
    }
    // Per-defect values: given once for all, or once per --defect; anything else is refused.
    let o = bearing(&[
        "solve",
        "--local",
        "--rpm",
        "4055",
        "--defect",
        "ball",
        "--defect",
        "outer",
        "--defect-span",
        "0.2",
        "--defect-span",
        "0.1",
        "--defect-span",
        "0.3",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--defect-span") && e.contains("3 times"), "{e}");
    let o = bearing(&[
        "solve",
        "--local",
        "--rpm",
        "4055",
        "--defect-depth",
        "1e-5",
    ]);
    assert_eq!(o.status.code(), Some(1));
    // A ball index out of range is the API's 400, naming the field.
    let o = bearing(&[
        "solve",
        "--local",
        "--rpm",
        "4055",
        "--defect",
        "ball",
        "--defect-ball",
        "9",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("model.defect.ball"), "{e}");
    // A bare --defect is still the study's outer defect: the one-base HB answer.
    let o = bearing(&["solve", "--local", "--rpm", "4055", "--defect", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["method"], "hb");
    assert_eq!(v["lines"][1]["label"], "2VC/2BPFO");
}

/// `bearing compare --model A --model B ...` (presets and files, named), its table and JSON; a
/// several-base `solve --csv` writes one row per line and `--plot` the window it states.
#[test]
fn compare_models_and_line_csv() {
    let file = tmp("unb.json");
    std::fs::write(&file, r#"{"rotor": {"unbalance_kg_m": 2.6e-4}}"#).unwrap();
    let spec = format!("rotor={}", file.display());
    let o = bearing(&[
        "compare", "--local", "--rpm", "4055", "--model", "healthy", "--model", &spec, "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let models = v["models"].as_array().unwrap();
    assert_eq!(models[0]["name"], "healthy");
    assert_eq!(models[1]["name"], "rotor");
    // The unbalanced rotor is told from the healthy one by 1X (the healthy bearing at 4055 rpm
    // has no 1X line at all: its response has the one base VC).
    let told: Vec<&str> = models[1]["telling"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["label"].as_str().unwrap())
        .collect();
    assert!(told.contains(&"1X"), "{told:?}");
    let o = bearing(&[
        "compare", "--local", "--rpm", "4055", "--model", "outer", "--model", "inner",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = stdout(&o);
    assert!(
        out.contains("inner (bases VC, 1X") && out.contains("BPFI−1X"),
        "{out}"
    );
    // Several models do not combine with the defect flags; an unknown preset names itself.
    let o = bearing(&[
        "compare", "--local", "--rpm", "4055", "--model", "outer", "--model", "inner", "--defect",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let o = bearing(&[
        "compare", "--local", "--rpm", "4055", "--model", "x", "--model", "nope",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nor a preset"));

    let csv = tmp("lines.csv");
    let plot = tmp("lines.svg");
    let o = bearing(&[
        "solve",
        "--local",
        "--rpm",
        "4055",
        "--model",
        "unbalanced",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
        "--window-periods",
        "30",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut rows = text.lines();
    assert_eq!(
        rows.next(),
        Some("k[VC 1X],label,frequency_hz,amp_x_delta0,amp_y_delta0,x_cos,x_sin,y_cos,y_sin")
    );
    assert!(rows.next().unwrap().starts_with(",mean,0,"));
    let one_x = text
        .lines()
        .find(|l| l.starts_with("0 1,1X,"))
        .expect("1X row");
    let f: Vec<f64> = one_x
        .split(',')
        .skip(2)
        .map(|v| v.parse().unwrap())
        .collect();
    // Its frequency is the shaft's (4055/60 Hz) and its amplitude √(cos² + sin²).
    assert!((f[0] - 4055.0 / 60.0).abs() < 1e-9);
    assert!((f[1] - f[3].hypot(f[4])).abs() < 1e-12 * f[1]);
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.contains("30 periods of VC") && svg.contains("1X"),
        "{}",
        &svg[..200]
    );
    let o = bearing(&["solve", "--local", "--rpm", "4055", "--window-periods", "0"]);
    assert_eq!(o.status.code(), Some(1));
}
