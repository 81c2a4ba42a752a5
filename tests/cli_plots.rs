//! `--plot FILE.svg|FILE.png` of the `bearing` CLI (issue 5, item 4), in `--local` mode: each
//! plot kind written in both formats; the SVG checked for its axis labels, the PNG decoded and
//! checked for its size and for being a drawing (many colours: antialiased text and lines),
//! not a blank canvas.

use bearing::plot::{COMPARE_SIZE, ORBIT_SIZE, SPECTRUM_SIZE, SWEEP_SIZE};
use std::collections::HashSet;
use std::path::PathBuf;
use std::process::{Command, Output};

fn bearing(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bearing"))
        .args(args)
        .output()
        .expect("run bearing")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bearing-plots-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Runs `args` followed by `--plot <stem>.svg`, then by `--plot <stem>.png`; returns the SVG
/// text and the decoded PNG.
fn both(stem: &str, args: &[&str]) -> (String, image::RgbImage) {
    let mut out = Vec::new();
    for ext in ["svg", "png"] {
        let path = tmp(&format!("{stem}.{ext}"));
        let _ = std::fs::remove_file(&path);
        let mut a = args.to_vec();
        let p = path.to_str().unwrap().to_string();
        a.extend(["--plot", &p]);
        let o = bearing(&a);
        assert!(
            o.status.success(),
            "{a:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(&format!("wrote {p}")),
            "{a:?}"
        );
        out.push(std::fs::read(&path).unwrap());
    }
    let svg = String::from_utf8(out[0].clone()).expect("SVG is UTF-8");
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
    assert!(svg.trim_end().ends_with("</svg>"));
    // The PNG signature, then a full decode.
    assert_eq!(&out[1][..8], b"\x89PNG\r\n\x1a\n");
    let png = image::load_from_memory_with_format(&out[1], image::ImageFormat::Png)
        .expect("decodable PNG")
        .to_rgb8();
    (svg, png)
}

/// The image is `size` and drawn on: a blank canvas has one colour; lines, filled bars and
/// antialiased glyphs give hundreds (257..2000 measured over these figures), so 50 leaves a
/// margin. Text was rasterised: the left 30 px strip of every figure holds only the rotated
/// y-axis description (the plotting areas start right of 70 px), which has to be inked (a
/// measured 267..597 dark pixels; 80 is about one short word).
fn assert_drawn(png: &image::RgbImage, size: (u32, u32)) {
    assert_eq!(png.dimensions(), size);
    let colours: HashSet<[u8; 3]> = png.pixels().map(|p| p.0).collect();
    assert!(colours.len() > 50, "{} distinct colours", colours.len());
    let dark = |x0: u32, x1: u32, y0: u32, y1: u32| {
        (x0..x1)
            .flat_map(|x| (y0..y1).map(move |y| (x, y)))
            .filter(|&(x, y)| png.get_pixel(x, y).0.iter().all(|&c| c < 100))
            .count()
    };
    let label = dark(0, 30, 60, size.1 - 60);
    assert!(
        label > 80,
        "{label} dark pixels in the y-axis description strip"
    );
}

fn assert_has(svg: &str, labels: &[&str]) {
    for l in labels {
        assert!(svg.contains(l), "SVG lacks {l:?}");
    }
}

#[test]
fn sweep_plot_svg_and_png() {
    let (svg, png) = both(
        "sweep",
        &[
            "sweep", "--local", "--from", "2200", "--to", "2500", "--step", "50",
        ],
    );
    assert_has(
        &svg,
        &[
            "shaft speed [rpm]",
            "amplitude [δ0 = half the radial clearance]",
            "|Y2| up",
            "y2 2345 rpm (up)",
        ],
    );
    assert_drawn(&png, SWEEP_SIZE);
}

#[test]
fn spectrum_plot_svg_and_png() {
    let (svg, png) = both(
        "spectrum",
        &["spectrum", "--local", "--rpm", "4055", "--defect"],
    );
    assert_has(
        &svg,
        &[
            "frequency [Hz]",
            "VC/BPFO",
            "2VC/2BPFO",
            "line spectrum at 4055 rpm",
        ],
    );
    assert_drawn(&png, SPECTRUM_SIZE);
}

#[test]
fn solve_plot_orbit_and_time_response() {
    let (svg, png) = both("solve", &["solve", "--local", "--rpm", "4055", "--defect"]);
    assert_has(
        &svg,
        &[
            "x (horizontal) [δ0 = 1.000 µm]",
            "y (vertical, up) [δ0 = 1.000 µm]",
            "time [ms]",
            "x(t), 3 periods of VC",
            "y(t), 3 periods of VC",
            "hb steady state at 4055 rpm (VC = 208.08 Hz)",
        ],
    );
    // The orbit reaches within a few orbit sizes of the clearance circle: it is drawn.
    assert_has(&svg, &["clearance circle |r| = δ0"]);
    assert_drawn(&png, ORBIT_SIZE);
    // Healthy at 2345 rpm the orbit is ~0.8 × 2 δ0, 7.6 δ0 below the centre: drawing the
    // circle would shrink it to a speck, and the caption says where the circle is instead.
    let (svg, _) = both("solve-2345", &["solve", "--local", "--rpm", "2345"]);
    assert_has(
        &svg,
        &["clearance circle r = 1.000 about (0, 0) out of view"],
    );
    assert!(!svg.contains("clearance circle |r| = δ0"));
    // rk returns the same coefficients, so the same figure.
    let (svg, png) = both(
        "solve-rk",
        &[
            "solve", "--local", "--rpm", "4055", "--defect", "--method", "rk",
        ],
    );
    assert_has(&svg, &["rk steady state at 4055 rpm", "time [ms]"]);
    assert_drawn(&png, ORBIT_SIZE);
}

#[test]
fn simulate_plot_time_response_and_orbit() {
    let (svg, png) = both(
        "simulate",
        &[
            "simulate",
            "--local",
            "--rpm",
            "4055",
            "--defect",
            "--duration",
            "0.02",
            "--sample-rate",
            "8192",
            "--csv",
            tmp("sim.csv").to_str().unwrap(),
        ],
    );
    assert_has(
        &svg,
        &[
            "x (horizontal) [µm]",
            "y (vertical, up) [µm]",
            "time [ms]",
            "RK simulation at 4055 rpm",
        ],
    );
    assert_drawn(&png, ORBIT_SIZE);
}

#[test]
fn compare_plot_grouped_bars() {
    let (svg, png) = both("compare", &["compare", "--local", "--rpm", "4055"]);
    // At 4055 rpm the amplitudes span 0.0023..1.34 µm: the log axis.
    assert_has(
        &svg,
        &[
            "amplitude [µm], log scale",
            "x: VC/BPFO",
            "x: 2VC/2BPFO",
            "y: VC/BPFO",
            "y: 2VC/2BPFO",
            "healthy",
            "defective",
            "× 33.4",
            "Healthy vs defective at 4055 rpm",
        ],
    );
    assert_drawn(&png, COMPARE_SIZE);
}

#[test]
fn bad_plot_extension_is_one_line_naming_plot() {
    for args in [
        &["spectrum", "--local", "--rpm", "4055"][..],
        &["compare", "--local", "--rpm", "4055"][..],
        &["solve", "--local", "--rpm", "4055"][..],
    ] {
        for bad in ["p.pdf", "p"] {
            let path = tmp(bad);
            let mut a = args.to_vec();
            a.extend(["--plot", path.to_str().unwrap()]);
            let o = bearing(&a);
            assert_eq!(o.status.code(), Some(1), "{a:?}");
            let e = String::from_utf8_lossy(&o.stderr);
            assert_eq!(e.trim_end().lines().count(), 1, "{e}");
            assert!(e.contains("--plot") && e.contains(".svg or .png"), "{e}");
            assert!(!path.exists());
        }
    }
}
