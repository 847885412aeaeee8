//! The browser viewer and the exports in headless Chromium (software WebGL through
//! SwiftShader), driven by `tests/browser/run.mjs`: the still frame against `animate`'s PNG,
//! the glb in the Khronos validator and in three.js's GLTFLoader, the SPZ against the PLY in
//! Spark, and the live page's controls against `forwardrobe view` (playback, a layer hidden, a
//! recolour, a try-on, a bad upload, the endpoints' errors and a clean shutdown). Without Node,
//! Chromium or the npm packages each test says SKIPPED (and fails under
//! FORWARDROBE_REQUIRE_BROWSER, which `.ci/run` sets after installing them).

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn forwardrobe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_forwardrobe"))
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{:?} failed: {}{}",
        cmd,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// One browser test at a time: software WebGL on 2 cores is slow enough without three
/// Chromiums competing.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A 6000-Gaussian skirt avatar (the animation fixture) saved in `dir`.
fn fixture(dir: &Path, name: &str) -> PathBuf {
    let model = body::builtin::builtin().unwrap();
    let av = avatar::animate::fixture::skirt_avatar(model, 6000, true).unwrap();
    let p = dir.join(name);
    av.save(&p, model).unwrap();
    p
}

/// `node run.mjs ARGS` in the driver folder, its JSON line parsed.
fn node(driver: &Path, args: &[&str]) -> serde_json::Value {
    let out = Command::new("node")
        .arg(driver.join("run.mjs"))
        .args(args)
        .current_dir(driver)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(line).unwrap_or_else(|e| {
        panic!(
            "run.mjs {args:?}: {e}\nstdout: {text}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert!(v.get("failure").is_none(), "run.mjs {args:?}: {v}");
    v
}

fn rgb(path: &Path) -> (u32, u32, Vec<f32>) {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    let (w, h) = img.dimensions();
    (
        w,
        h,
        img.into_raw().iter().map(|&b| b as f32 / 255.0).collect(),
    )
}

fn psnr(a: &Path, b: &Path) -> f64 {
    let (wa, ha, pa) = rgb(a);
    let (wb, hb, pb) = rgb(b);
    assert_eq!(
        (wa, ha),
        (wb, hb),
        "{} and {} differ in size",
        a.display(),
        b.display()
    );
    common::metrics::psnr(&pa, &pb)
}

#[test]
fn still_frame_in_the_browser_matches_animate() {
    let Some(driver) = testkit::browser("still_frame_in_the_browser_matches_animate") else {
        return;
    };
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let av = fixture(dir.path(), "a.fwr");
    let web = dir.path().join("web");
    let frames = dir.path().join("frames");
    let a = av.to_str().unwrap();
    run_ok(
        forwardrobe()
            .args(["export-web", a, "--motion", "walk", "--frames", "30", "-o"])
            .arg(&web),
    );
    run_ok(
        forwardrobe()
            .args([
                "animate", a, "--motion", "walk", "--frames", "30", "--camera", "front",
            ])
            .args(["--size", "256", "-o"])
            .arg(&frames),
    );
    let w = web.to_str().unwrap();
    for k in [0usize, 14, 29] {
        let shot = dir.path().join(format!("still{k}.png"));
        let q = format!("frame={k}&camera=front&size=256&still=1");
        let r = node(&driver, &["still", w, &q, "256", shot.to_str().unwrap()]);
        assert_eq!(r["title"], "ready", "{r}");
        let p = psnr(&frames.join(format!("frame_{k:05}.png")), &shot);
        testkit::notice(&format!(
            "still frame {k}: browser vs animate {p:.2} dB ({}ms to open)",
            r["openMs"]
        ));
        // Spark and the project's rasterizer differ in quantisation (16-bit centres, 8-bit
        // skin weights), in the top-4 skinning and in how blended skinning shapes a Gaussian.
        assert!(p >= 30.0, "frame {k}: {p:.2} dB < 30 dB");
    }
    // A frame past the motion is refused with a title saying so.
    let r = node(
        &driver,
        &["still", w, "frame=999&still=1&size=64", "64", "/dev/null"],
    );
    let t = r["title"].as_str().unwrap_or_default();
    assert!(t.starts_with("error:") && t.contains("frame=999"), "{r}");
}

#[test]
fn glb_validates_and_loads_in_three_and_spz_renders_like_ply_in_spark() {
    let Some(driver) =
        testkit::browser("glb_validates_and_loads_in_three_and_spz_renders_like_ply_in_spark")
    else {
        return;
    };
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let av = fixture(dir.path(), "a.fwr");
    let a = av.to_str().unwrap();
    let web = dir.path().join("web");
    run_ok(
        forwardrobe()
            .args(["export-web", a, "--motion", "walk", "--frames", "10", "-o"])
            .arg(&web),
    );
    let glb = web.join("a.glb");
    let said = run_ok(
        forwardrobe()
            .args(["export", a, "--format", "glb", "--motion", "walk", "-o"])
            .arg(&glb),
    );
    // The 6,000 Gaussians and the seam closing's bridging copies of the skirt.
    let written: u64 = said
        .split("(glb, ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no Gaussian count in {said:?}"));
    assert!(written > 6000, "{said}");
    let report = node(&driver, &["validate", glb.to_str().unwrap()]);
    assert_eq!(report["errors"], 0, "{report}");
    assert_eq!(report["warnings"], 0, "{report}");
    let loaded = node(&driver, &["gltf", web.to_str().unwrap(), "a.glb"]);
    assert_eq!(loaded["title"], "ready", "{loaded}");
    let r = &loaded["result"];
    assert_eq!(r["points"], written, "{loaded}");
    assert_eq!(r["bones"], 55, "{loaded}");
    assert_eq!(r["animations"], 1, "{loaded}");
    // A rotation track per joint and the root's translation.
    assert_eq!(r["tracks"], 56, "{loaded}");
    // SPZ and PLY of the canonical avatar, each alone in Spark, look alike.
    let ply = web.join("a.ply");
    let spz = web.join("a.spz");
    run_ok(
        forwardrobe()
            .args(["export", a, "--format", "ply", "-o"])
            .arg(&ply),
    );
    run_ok(
        forwardrobe()
            .args(["export", a, "--format", "spz", "-o"])
            .arg(&spz),
    );
    let (sp, ss) = (dir.path().join("ply.png"), dir.path().join("spz.png"));
    let w = web.to_str().unwrap();
    for (file, shot) in [("a.ply", &sp), ("a.spz", &ss)] {
        let r = node(&driver, &["splat", w, file, "256", shot.to_str().unwrap()]);
        assert_eq!(r["title"], "ready", "{file}: {r}");
    }
    let p = psnr(&sp, &ss);
    testkit::notice(&format!("SPZ vs PLY in Spark: {p:.2} dB"));
    // SPZ keeps 8 bits a colour, scale and rotation component.
    assert!(p >= 30.0, "SPZ renders {p:.2} dB from the PLY");
    // The extension must match the format.
    let out = forwardrobe()
        .args(["export", a, "--format", "glb", "-o"])
        .arg(dir.path().join("x.ply"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("extension"));
}

/// One HTTP/1.1 request; the status and the body.
fn http(addr: &str, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    )
    .unwrap();
    s.write_all(body).unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    let mut rest = raw[split + 4..].to_vec();
    if head
        .to_ascii_lowercase()
        .contains("transfer-encoding: chunked")
    {
        rest = dechunk(&rest);
    }
    (status, rest)
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let eol = b.windows(2).position(|w| w == b"\r\n").unwrap();
        let n = usize::from_str_radix(std::str::from_utf8(&b[..eol]).unwrap().trim(), 16).unwrap();
        if n == 0 {
            return out;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + n]);
        b = &b[eol + 2 + n + 2..];
    }
}

/// The pixels where `a` and `b` differ by more than 0.1 in some channel.
fn diff(a: &[f32], b: &[f32]) -> Vec<bool> {
    a.chunks(3)
        .zip(b.chunks(3))
        .map(|(x, y)| x.iter().zip(y).any(|(p, q)| (p - q).abs() > 0.1))
        .collect()
}

fn mean_rgb(px: &[f32], mask: &[bool]) -> [f32; 3] {
    let mut s = [0.0f32; 3];
    let mut n = 0.0f32;
    for (p, &m) in px.chunks(3).zip(mask) {
        if m {
            for c in 0..3 {
                s[c] += p[c];
            }
            n += 1.0;
        }
    }
    s.map(|v| v / n.max(1.0))
}

#[test]
fn view_server_page_controls_endpoints_and_shutdown() {
    let Some(driver) = testkit::browser("view_server_page_controls_endpoints_and_shutdown") else {
        return;
    };
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let av = fixture(dir.path(), "a.fwr");
    let wardrobe = dir.path().join("wardrobe");
    std::fs::create_dir_all(&wardrobe).unwrap();
    let other = fixture(dir.path(), "b.fwr");
    run_ok(
        forwardrobe()
            .args([
                "recolor",
                other.to_str().unwrap(),
                "--colour",
                "#30c040",
                "-o",
            ])
            .arg(wardrobe.join("green.fwr")),
    );
    let mut child = forwardrobe()
        .args([
            "view",
            av.to_str().unwrap(),
            "--motion",
            "walk",
            "--frames",
            "30",
            "--port",
            "0",
        ])
        .arg("--wardrobe")
        .arg(&wardrobe)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    let url = first
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no URL in {first:?}"))
        .to_string();
    let addr = url
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_string();

    // The endpoints refuse bad requests with a JSON error and stay up.
    let (s, b) = http(
        &addr,
        "POST",
        "/api/recolor",
        br##"{"layer":"nope","colour":"#zzz"}"##,
    );
    assert_eq!(s, 400, "{}", String::from_utf8_lossy(&b));
    let (s, b) = http(&addr, "POST", "/api/motion", br#"{"name":"moonwalk"}"#);
    assert_eq!(s, 400);
    assert!(String::from_utf8_lossy(&b).contains("moonwalk"));
    let (s, _) = http(&addr, "POST", "/api/motion", b"not json");
    assert_eq!(s, 400);
    let (s, _) = http(&addr, "GET", "/api/download/frame.ply?frame=abc", b"");
    assert_eq!(s, 400);
    let (s, b) = http(&addr, "GET", "/api/download/frame.ply?frame=100000", b"");
    assert_eq!(s, 400, "{}", String::from_utf8_lossy(&b));
    let (s, b) = http(&addr, "POST", "/api/tryon", br#"{"garment":"../a.fwr"}"#);
    assert_eq!(s, 400);
    assert!(String::from_utf8_lossy(&b).contains("not in the wardrobe"));
    let (s, _) = http(&addr, "GET", "/no/such/file", b"");
    assert_eq!(s, 404);
    let (s, b) = http(&addr, "GET", "/api/download/avatar.fwr", b"");
    assert_eq!(s, 200);
    let model = body::builtin::builtin().unwrap();
    let back = avatar::Avatar::from_bytes(Path::new("download.fwr"), &b, model).unwrap();
    assert_eq!(back.garments.len(), 1);
    let (s, b) = http(&addr, "GET", "/api/download/frame.ply?frame=3", b"");
    assert_eq!(s, 200);
    assert!(b.starts_with(b"ply\n"));
    let (s, b) = http(&addr, "GET", "/api/download/animation.gif", b"");
    assert_eq!(s, 200);
    assert_eq!(avatar::animate::output::gif_frame_count(&b).unwrap(), 30);
    // An uploaded motion file becomes the page's motion and joins the list.
    let npz = dir.path().join("spin.npz");
    run_ok(forwardrobe().args(["motion", "convert", "twirl"]).arg(&npz));
    let (s, b) = http(
        &addr,
        "POST",
        "/api/upload?name=spin.npz",
        &std::fs::read(&npz).unwrap(),
    );
    assert_eq!(s, 200, "{}", String::from_utf8_lossy(&b));
    let m: serde_json::Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(m["motion"]["name"], "spin");
    assert!(m["motions"].as_array().unwrap().iter().any(|n| n == "spin"));
    let (s, b) = http(&addr, "POST", "/api/motion", br#"{"name":"walk"}"#);
    assert_eq!(s, 200, "{}", String::from_utf8_lossy(&b));

    // The page: playback, a layer hidden, a recolour, a try-on and a bad upload.
    let shots = dir.path().join("shots");
    std::fs::create_dir_all(&shots).unwrap();
    let r = node(&driver, &["session", &url, shots.to_str().unwrap()]);
    assert_eq!(r["title"], "ready", "{r}");
    let steps = &r["steps"];
    testkit::notice(&format!(
        "view session: {steps} (opened in {} ms)",
        r["openMs"]
    ));
    assert_ne!(
        steps["play"]["before"], steps["play"]["after"],
        "playback did not advance: {r}"
    );
    let (_, _, base) = rgb(&shots.join("base.png"));
    let (_, _, hidden) = rgb(&shots.join("hidden.png"));
    let (_, _, recolored) = rgb(&shots.join("recolored.png"));
    let (_, _, tryon) = rgb(&shots.join("tryon.png"));
    let garment = diff(&base, &hidden);
    let count = garment.iter().filter(|&&m| m).count();
    assert!(
        count > 500,
        "hiding the garment changed only {count} pixels"
    );
    let body_px: Vec<bool> = base
        .chunks(3)
        .zip(&garment)
        .map(|(p, &g)| !g && p.iter().any(|&v| v < 0.9))
        .collect();
    // The recolour moves the garment toward blue and leaves the body as it was.
    let (g0, g1) = (mean_rgb(&base, &garment), mean_rgb(&recolored, &garment));
    assert!(
        g1[2] - g1[0] > g0[2] - g0[0] + 0.1,
        "garment {g0:?} -> {g1:?} did not turn blue"
    );
    let (b0, b1) = (mean_rgb(&base, &body_px), mean_rgb(&recolored, &body_px));
    assert!(
        (0..3).all(|c| (b0[c] - b1[c]).abs() < 0.03),
        "body {b0:?} -> {b1:?} changed"
    );
    // The try-on dresses the avatar in the wardrobe's green garment.
    let g2 = mean_rgb(&tryon, &garment);
    assert!(
        g2[1] - g2[2] > 0.1,
        "garment after try-on {g2:?} is not green"
    );
    assert_eq!(steps["recolor"]["error"], "", "{r}");
    assert_eq!(steps["tryon"]["error"], "", "{r}");
    assert_eq!(steps["badUpload"]["status"], 400, "{r}");
    assert!(
        steps["badUpload"]["body"]["error"]
            .as_str()
            .unwrap_or_default()
            .contains("bad.npz"),
        "{r}"
    );
    assert_eq!(steps["alive"], 200, "{r}");

    // SIGTERM stops the server cleanly.
    run_ok(Command::new("kill").args(["-TERM", &child.id().to_string()]));
    let status = child.wait().unwrap();
    let rest: Vec<String> = lines.map_while(|l| l.ok()).collect();
    assert!(status.success(), "view exited with {status}");
    assert!(rest.iter().any(|l| l == "stopped"), "{rest:?}");
}
