//! `illum view` for real: the viewer starts under a virtual X server (Xvfb), draws the
//! `spheres` demo, saves a screenshot of its window and closes. The screenshot must not be
//! blank, its side panel must hold something (text and widgets), and its 3D view must show
//! the scene: the bytes of `illum render --engine raster` of the same scene and size. Where
//! Xvfb or a GPU adapter is missing the test prints SKIP (with `ILLUM_REQUIRE_DISPLAY=1`, as
//! CI sets it once Xvfb and lavapipe are installed, it fails instead).
#![cfg(feature = "gpu")]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn required() -> bool {
    std::env::var("ILLUM_REQUIRE_DISPLAY").is_ok_and(|v| v == "1")
}

fn skip(why: &str) {
    if required() {
        panic!("ILLUM_REQUIRE_DISPLAY=1 but {why}");
    }
    eprintln!("SKIP: illum view under Xvfb: {why}");
}

/// The X server's lock file and socket for display `n`.
fn display_files(n: u32) -> (PathBuf, PathBuf) {
    (PathBuf::from(format!("/tmp/.X{n}-lock")), PathBuf::from(format!("/tmp/.X11-unix/X{n}")))
}

/// A running Xvfb and its display number. On drop it is killed (SIGKILL, so it cannot remove
/// its own lock file and socket) and its files are removed, so that runs do not use up the
/// display numbers.
struct Xvfb(Child, u32);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
        let (lock, socket) = display_files(self.1);
        let _ = std::fs::remove_file(lock);
        let _ = std::fs::remove_file(socket);
    }
}

/// Whether display `n` belongs to a running X server: its lock file names a live process (a
/// lock whose process is gone is stale, left by a server that was killed).
fn display_in_use(n: u32) -> bool {
    let (lock, socket) = display_files(n);
    match std::fs::read_to_string(&lock) {
        Ok(pid) => pid.trim().parse::<u32>().map_or(true, |p| Path::new(&format!("/proc/{p}")).exists()),
        Err(_) => socket.exists(),
    }
}

/// Starts Xvfb on a free display number; None where it cannot run here.
fn start_xvfb() -> Option<(Xvfb, String)> {
    for n in 90..120u32 {
        if display_in_use(n) {
            continue;
        }
        // A stale lock and socket go first: the socket is how readiness is seen below.
        let (lock, socket) = display_files(n);
        let _ = std::fs::remove_file(&lock);
        let _ = std::fs::remove_file(&socket);
        let child = Command::new("Xvfb")
            .args([
                format!(":{n}"),
                "-screen".into(),
                "0".into(),
                "1280x800x24".into(),
                "-nolisten".into(),
                "tcp".into(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let x = Xvfb(child, n);
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if socket.exists() {
                return Some((x, format!(":{n}")));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        return None;
    }
    None
}

fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    (img.width(), img.height(), img.into_raw())
}

#[test]
fn the_viewer_shows_the_scene_under_xvfb() {
    let Some((_xvfb, display)) = start_xvfb() else {
        return skip("Xvfb is not installed or does not start (apt-get install xvfb)");
    };
    let dir = std::env::temp_dir().join(format!("illum-view-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let runtime = dir.join("xdg");
    std::fs::create_dir_all(&runtime).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&runtime, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    let (w, h) = (320u32, 180u32);
    let shot = dir.join("shot.png");
    let out = Command::new(env!("CARGO_BIN_EXE_illum"))
        .args(["view", "--size", &format!("{w}x{h}"), "--frames", "12", "--screenshot"])
        .arg(&shot)
        .env("DISPLAY", &display)
        .env("XDG_RUNTIME_DIR", &runtime)
        .env_remove("WAYLAND_DISPLAY")
        .current_dir(&dir)
        .output()
        .expect("run illum view");
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        if stderr.contains("no GPU adapter") || stderr.contains("cannot open the viewer window") {
            return skip(&format!("the viewer could not start: {stderr}"));
        }
        panic!("illum view failed: {stderr}");
    }
    let (sw, sh, px) = read_png(&shot);
    eprintln!("screenshot {sw}×{sh}: {stderr}");
    assert!(sw >= w + 300 && sh >= h, "the window is {sw}×{sh}, expected the {w}×{h} view beside the panel");

    // Not blank: the panel (left) and the view (right) both vary.
    let region_std = |x0: u32, x1: u32, y0: u32, y1: u32| {
        let mut v = Vec::new();
        for y in y0..y1 {
            for x in x0..x1 {
                let i = ((y * sw + x) * 3) as usize;
                v.push(px[i] as f64 + px[i + 1] as f64 + px[i + 2] as f64);
            }
        }
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt()
    };
    assert!(region_std(0, 300, 0, sh) > 10.0, "the side panel is blank");
    assert!(region_std(sw - w, sw, 0, h) > 10.0, "the 3D view is blank");

    // Shows the scene: the view's pixels are the headless raster render's.
    let reference = dir.join("ref.png");
    let r = Command::new(env!("CARGO_BIN_EXE_illum"))
        .args(["render", "--engine", "raster", "--width", &w.to_string(), "--height", &h.to_string(), "-o"])
        .arg(&reference)
        .current_dir(&dir)
        .output()
        .expect("run illum render");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let (rw, rh, rp) = read_png(&reference);
    assert_eq!((rw, rh), (w, h));
    // The view is centred in the area right of the panel: find its offset (within a few px).
    let mut best = (f64::INFINITY, 0u32, 0u32);
    for oy in 0..=(sh - h).min(8) {
        for ox in (sw - w).saturating_sub(8)..=(sw - w) {
            let mut sum = 0.0;
            for y in 0..h {
                for x in 0..w {
                    let i = (((y + oy) * sw + x + ox) * 3) as usize;
                    let j = ((y * w + x) * 3) as usize;
                    for c in 0..3 {
                        sum += (px[i + c] as f64 - rp[j + c] as f64).abs();
                    }
                }
            }
            let mad = sum / (w * h * 3) as f64;
            if mad < best.0 {
                best = (mad, ox, oy);
            }
        }
    }
    eprintln!("view at ({}, {}): mean |screenshot − raster render| = {:.3} (8-bit)", best.1, best.2, best.0);
    assert!(best.0 < 1.0, "the 3D view does not show the raster render of the scene (mean abs diff {:.2})", best.0);

    // "render with trace (CPU)": the CPU render of the view arrives in its panel and agrees
    // with the raster view (the twins; spheres demo, 4 samples either way).
    let out = Command::new(env!("CARGO_BIN_EXE_illum"))
        .args(["view", "--size", &format!("{w}x{h}"), "--trace", "--frames", "4", "--json"])
        .env("DISPLAY", &display)
        .env("XDG_RUNTIME_DIR", &runtime)
        .env_remove("WAYLAND_DISPLAY")
        .current_dir(&dir)
        .output()
        .expect("run illum view --trace");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(json.trim()).unwrap_or_else(|e| panic!("{e}: {json}"));
    eprintln!("with --trace: {v}");
    let psnr = v["trace_vs_raster"]["psnr_db"].as_f64().expect("the trace render was compared with the view");
    assert!(psnr > 40.0, "raster and trace differ in the viewer: PSNR {psnr} dB");
    let _ = std::fs::remove_dir_all(&dir);
}
