//! The replay page and the SVG plot of a run, built from a synthetic recording through the library
//! API. The page is loaded in headless Chromium with networking made impossible; without a
//! browser these tests fail (set `RNNC_SKIP_BROWSER=1` to skip them knowingly).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rnnc::robot::model::{Geometry, Pose, Shape};
use rnnc::robot::plot::{Options, to_svg, to_svg_with};
use rnnc::robot::record::{FootGeom, Frame, Limb, LinkGeom, Recording, TerrainBox};
use rnnc::robot::replay::to_html;

const HOSTILE: &str = "</script><script>alert(1)</script>";

/// Quaternion `[w, x, y, z]` of a rotation by `a` about y.
fn rot_y(a: f64) -> [f64; 4] {
    [(a / 2.0).cos(), 0.0, (a / 2.0).sin(), 0.0]
}

/// `v` rotated by `a` about y.
fn turn_y(a: f64, v: [f64; 3]) -> [f64; 3] {
    [v[0] * a.cos() + v[2] * a.sin(), v[1], -v[0] * a.sin() + v[2] * a.cos()]
}

fn boxed(size: [f64; 3], xyz: [f64; 3]) -> Shape {
    Shape { origin: Pose { xyz, rpy: [0.0; 3] }, geometry: Geometry::Box { size } }
}

/// A walking-stick figure: a torso gliding forward at 0.2 m/s and a two-box leg swinging under it
/// (hip ±0.5 rad and knee 0.4 rad at 1 Hz), then `extra` small boxes (arms, say) swinging at the
/// torso's sides; a sphere foot and a cylinder on the torso exercise the other shapes. Ground and
/// one step as terrain. Frames at `hz` for `seconds`, t = i / hz for i in 0..seconds*hz.
fn synthetic(extra: usize, seconds: f64, hz: f64) -> Recording {
    let mut links = vec![
        LinkGeom {
            name: "torso".into(),
            shapes: vec![
                boxed([0.16, 0.24, 0.28], [0.0, 0.0, 0.0]),
                Shape {
                    origin: Pose { xyz: [0.0, 0.0, 0.2], rpy: [PI / 2.0, 0.0, 0.0] },
                    geometry: Geometry::Cylinder { radius: 0.05, length: 0.1 },
                },
            ],
        },
        LinkGeom { name: "thigh".into(), shapes: vec![boxed([0.07, 0.08, 0.26], [0.0, 0.0, -0.13])] },
        LinkGeom {
            name: "shin".into(),
            shapes: vec![
                boxed([0.06, 0.07, 0.24], [0.0, 0.0, -0.12]),
                Shape {
                    origin: Pose { xyz: [0.03, 0.0, -0.25], rpy: [0.0; 3] },
                    geometry: Geometry::Sphere { radius: 0.04 },
                },
            ],
        },
    ];
    for k in 0..extra {
        links.push(LinkGeom { name: format!("arm{k}"), shapes: vec![boxed([0.04, 0.04, 0.2], [0.0, 0.0, -0.1])] });
    }
    let n = (seconds * hz).round() as usize;
    let frames = (0..n)
        .map(|i| {
            let t = i as f64 / hz;
            let w = 2.0 * PI * t;
            let torso = [0.2 * t, 0.0, 0.68];
            let (hip, knee) = (0.5 * w.sin(), 0.4 * (1.0 - w.cos()));
            let hip_at = [torso[0], torso[1], torso[2] - 0.14];
            let knee_off = turn_y(hip, [0.0, 0.0, -0.26]);
            let knee_at = [hip_at[0] + knee_off[0], hip_at[1], hip_at[2] + knee_off[2]];
            let pose = |p: [f64; 3], q: [f64; 4]| [p[0], p[1], p[2], q[0], q[1], q[2], q[3]];
            let mut poses =
                vec![pose(torso, [1.0, 0.0, 0.0, 0.0]), pose(hip_at, rot_y(hip)), pose(knee_at, rot_y(hip - knee))];
            for k in 0..extra {
                // Swinging about a tilted axis and swaying a little, so that every number of the
                // pose is non-zero, as in a real robot's recording (this sizes the file honestly).
                let side = if k.is_multiple_of(2) { 0.14 } else { -0.14 };
                let sway = 0.013 * (w + k as f64).sin();
                let at = [torso[0] + sway, side + sway, torso[2] + 0.1 - 0.02 * (k / 2) as f64 + sway];
                let (s, c) = (0.3 * (w + k as f64).sin()).sin_cos();
                let axis = [0.29, 0.94, 0.19];
                poses.push(pose(at, [c, axis[0] * s, axis[1] * s, axis[2] * s]));
            }
            Frame {
                t,
                links: poses,
                angles: vec![hip, -knee],
                targets: vec![hip, -knee],
                sensors: vec![],
                // No pad is loaded for a quarter of each cycle: the CoP goes missing.
                cop: if (t % 1.0) < 0.75 { Some([0.2 * t + 0.03, 0.01 * w.cos()]) } else { None },
                torso_rpy: [0.05 * w.sin(), 0.1 * w.cos(), 0.0],
                ..Frame::default()
            }
        })
        .collect();
    Recording {
        robot: "stick".into(),
        links,
        terrain: vec![
            TerrainBox {
                center: Vector3::new(0.0, 0.0, -0.05),
                half: Vector3::new(10.0, 10.0, 0.05),
                rotation: UnitQuaternion::identity(),
            },
            TerrainBox {
                center: Vector3::new(0.9, 0.0, 0.02),
                half: Vector3::new(0.15, 0.4, 0.02),
                rotation: UnitQuaternion::identity(),
            },
        ],
        joints: vec!["hip".into(), "knee".into()],
        sensors: vec![],
        frames,
        ..Recording::default()
    }
}

/// [`synthetic`] with what a robot run adds: two feet on the shin (the first touching for three
/// quarters of each second, with the CoP; the second for the second half), a limb, three probed
/// neurons, the mass, and the CoP on the step (z = 0.04 m) from 1.0 to 1.5 s.
fn instrumented(seconds: f64, hz: f64) -> Recording {
    let mut rec = synthetic(0, seconds, hz);
    let sole = vec![[-0.05, -0.03], [0.05, -0.03], [0.05, 0.03], [-0.05, 0.03]];
    rec.feet =
        vec![FootGeom { name: "l".into(), link: 2, sole: sole.clone() }, FootGeom { name: "r".into(), link: 2, sole }];
    rec.limbs = vec![Limb { name: "left leg".into(), joints: vec![0, 1] }];
    rec.probes = vec!["reflex.cop".into(), "reflex.fix".into(), "osc.phase".into()];
    rec.mass = 10.0;
    for f in &mut rec.frames {
        let (t, w) = (f.t, 2.0 * PI * f.t);
        let touching = vec![(t % 1.0) < 0.75, (t % 1.0) >= 0.5];
        f.foot_force = touching.iter().map(|&on| if on { 49.0 } else { 0.0 }).collect();
        f.touching = touching;
        f.cop_z = f.cop.map(|_| if (1.0..1.5).contains(&t) { 0.04 } else { 0.0 });
        f.probes = vec![0.01 * w.sin(), -0.15 * w.sin(), w % (2.0 * PI)];
    }
    rec
}

/// Where this test's files go: cargo's per-target scratch directory, so nothing is left in /tmp.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("replay").join(name);
    // A previous run's files are stale by definition.
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch directory");
    dir
}

/// The Chromium binary, or `None` when the browser tests are knowingly skipped. `RNNC_CHROMIUM`
/// names the binary explicitly (and then nothing else is tried); otherwise `chromium` on `PATH`
/// or Debian's `/usr/bin/chromium`.
fn chromium() -> Option<PathBuf> {
    let found = match std::env::var_os("RNNC_CHROMIUM") {
        Some(explicit) => Some(PathBuf::from(explicit)).filter(|c| c.is_file()),
        None => std::env::var_os("PATH")
            .and_then(|p| std::env::split_paths(&p).map(|d| d.join("chromium")).find(|c| c.is_file()))
            .or_else(|| Some(PathBuf::from("/usr/bin/chromium")).filter(|c| c.is_file())),
    };
    if found.is_some() {
        return found;
    }
    if std::env::var("RNNC_SKIP_BROWSER").as_deref() == Ok("1") {
        eprintln!();
        eprintln!("!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!");
        eprintln!("!!! RNNC_SKIP_BROWSER=1: the replay page is NOT being tested in a browser !!!");
        eprintln!("!!! Install Debian's `chromium` package to run these tests.               !!!");
        eprintln!("!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!!");
        eprintln!();
        return None;
    }
    panic!(
        "chromium not found (RNNC_CHROMIUM, PATH, /usr/bin/chromium): the replay page must be tested in a \
         browser. Install Debian's chromium: `sudo apt-get install chromium` (or set RNNC_SKIP_BROWSER=1 \
         to skip these tests knowingly)"
    );
}

/// The flags every browser run uses. Networking is made impossible: every request goes to a proxy
/// on a closed local port (`<-loopback>` removes the implicit exemption of localhost) and no host
/// name resolves; the page's own Content Security Policy forbids such loads besides.
fn chromium_args(profile: &Path) -> Vec<String> {
    vec![
        "--headless".into(),
        "--no-sandbox".into(),
        "--disable-gpu".into(),
        "--disable-dev-shm-usage".into(),
        "--disable-background-networking".into(),
        "--no-first-run".into(),
        format!("--user-data-dir={}", profile.display()),
        "--proxy-server=127.0.0.1:9".into(),
        "--proxy-bypass-list=<-loopback>".into(),
        "--host-resolver-rules=MAP * ~NOTFOUND".into(),
        "--virtual-time-budget=5000".into(),
    ]
}

/// Loads `page` in headless Chromium and returns the DOM after the page has run for 5 s of virtual
/// time. A stuck browser is killed after two minutes.
fn dump_dom(browser: &Path, page: &Path, dir: &Path) -> String {
    let profile = dir.join("profile");
    let out_path = dir.join("dom.html");
    let err_path = dir.join("chromium.stderr");
    let out = std::fs::File::create(&out_path).expect("create dom file");
    let err = std::fs::File::create(&err_path).expect("create stderr file");
    let mut child = Command::new(browser)
        .args(chromium_args(&profile))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .expect("start chromium");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for chromium") {
            break status;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 120 s; stderr in {}", err_path.display());
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let dom = std::fs::read_to_string(&out_path).expect("read dom");
    assert!(
        status.success() && dom.contains("</html>"),
        "chromium failed ({status}); stderr: {}",
        std::fs::read_to_string(&err_path).unwrap_or_default()
    );
    // The profile is megabytes of browser state nobody needs afterwards.
    let _ = std::fs::remove_dir_all(&profile);
    dom
}

/// The value of attribute `name` on the `<body>` tag of `dom`.
fn body_attr(dom: &str, name: &str) -> Option<String> {
    let start = dom.find("<body")?;
    let tag = &dom[start..start + dom[start..].find('>')?];
    let key = format!("{name}=\"");
    let at = tag.find(&key)? + key.len();
    Some(tag[at..at + tag[at..].find('"')?].to_string())
}

/// The text of `<pre id="errors">`.
fn errors(dom: &str) -> String {
    let open = "<pre id=\"errors\">";
    let at = dom.find(open).expect("the page has <pre id=\"errors\">") + open.len();
    dom[at..at + dom[at..].find("</pre>").expect("</pre>")].to_string()
}

/// Writes the page, loads it and checks what the page says it did.
fn load_and_check(rec: &Recording, title: &str, name: &str, expect_frames: usize) -> Option<String> {
    let browser = chromium()?;
    let dir = scratch(name);
    let page = dir.join("page.html");
    std::fs::write(&page, to_html(rec, title)).expect("write page");
    let dom = dump_dom(&browser, &page, &dir);
    let errs = errors(&dom);
    assert!(errs.is_empty(), "the page reported errors ({}):\n{errs}", page.display());
    let drawn: usize = body_attr(&dom, "data-drawn")
        .unwrap_or_else(|| panic!("no data-drawn on <body>: the page never drew ({})", page.display()))
        .parse()
        .expect("data-drawn is a number");
    assert!(drawn > 0, "data-drawn = 0 ({})", page.display());
    assert_eq!(body_attr(&dom, "data-frames"), Some(expect_frames.to_string()), "{}", page.display());
    Some(dom)
}

/// Every way a page could pull something from the network.
fn assert_no_remote_refs(html: &str) {
    let lower = html.to_ascii_lowercase();
    for needle in ["http://", "https://", "src=", "href=", "url(", "@import", "import(", "<link", "<iframe"] {
        assert!(!lower.contains(needle), "the page contains {needle:?}");
    }
}

#[test]
fn replay_page_draws_in_a_browser_without_network() {
    let rec = synthetic(0, 2.0, 100.0);
    assert_eq!(rec.frames.len(), 200);
    let html = to_html(&rec, "synthetic stick");
    assert_no_remote_refs(&html);
    assert!(html.contains("<canvas"), "a canvas renderer");
    // 200 frames at t = 0, 0.01, ..., 1.99 s, at most one per 1/60 s slot: every slot 0..=119 has
    // a frame (slots are wider than the frame step), so 120 frames are kept.
    let Some(dom) = load_and_check(&rec, "synthetic stick", "synthetic", 120) else { return };
    assert!(dom.contains("synthetic stick"), "the title is shown");
}

/// Appended to a page: works every control once (views, speeds, play/pause, slider, orbit drag,
/// wheel zoom, double click, keys), then reports the time readout when the page has redrawn:
/// as soon as it shows the slider's moment, or what it shows after 4 s (of the browser's virtual
/// time: a loaded machine may delay the first animation frame past a fixed wait).
const EXERCISE: &str = r#"<script>
(function () {
  var c = document.getElementById("view");
  function each(sel, f) { Array.prototype.forEach.call(document.querySelectorAll(sel), f); }
  function pointer(type, x, y) {
    c.dispatchEvent(new PointerEvent(type, { clientX: x, clientY: y, pointerId: 7, bubbles: true }));
  }
  function wheel(dy) { c.dispatchEvent(new WheelEvent("wheel", { deltaY: dy, bubbles: true, cancelable: true })); }
  each("button[data-speed]", function (b) { b.click(); });
  each("button[data-view]", function (b) {
    b.click();
    pointer("pointerdown", 300, 200); pointer("pointermove", 340, 230); pointer("pointerup", 340, 230);
    wheel(-300); wheel(200);
    c.dispatchEvent(new MouseEvent("dblclick", { bubbles: true }));
  });
  document.querySelector('button[data-view="persp"]').click();
  pointer("pointerdown", 300, 200); pointer("pointermove", 200, 100); pointer("pointerup", 200, 100);
  document.getElementById("play").click();
  document.getElementById("play").click();
  document.dispatchEvent(new KeyboardEvent("keydown", { key: "ArrowRight", bubbles: true }));
  document.dispatchEvent(new KeyboardEvent("keydown", { key: " ", bubbles: true }));
  document.dispatchEvent(new KeyboardEvent("keydown", { key: " ", bubbles: true }));
  var s = document.getElementById("slider");
  s.value = "90";
  s.dispatchEvent(new Event("input", { bubbles: true }));
  var since = Date.now();
  (function report() {
    var shown = document.getElementById("time").textContent;
    if (shown.indexOf("1.50 /") === 0 || Date.now() - since > 4000) document.body.dataset.exercised = shown;
    else setTimeout(report, 100);
  })();
})();
</script>"#;

#[test]
fn every_control_works_without_errors() {
    let rec = synthetic(0, 2.0, 100.0);
    let Some(browser) = chromium() else { return };
    let dir = scratch("controls");
    let page = dir.join("page.html");
    let html = to_html(&rec, "controls").replace("</body>", &format!("{EXERCISE}</body>"));
    std::fs::write(&page, html).expect("write page");
    let dom = dump_dom(&browser, &page, &dir);
    assert!(errors(&dom).is_empty(), "{}", errors(&dom));
    // Frame 90 of the 120 kept is the first of slot 90 (1.5 s): t = 1.50 s, paused by the slider.
    assert_eq!(body_attr(&dom, "data-exercised").as_deref(), Some("1.50 / 1.99 s"), "{}", page.display());
}

#[test]
fn the_browser_really_has_no_network() {
    // The control experiment for the test above: a page that tries to load from an address that
    // would answer (TEST-NET, never routed) and from a host name must see both loads fail.
    let Some(browser) = chromium() else { return };
    let dir = scratch("no-network");
    let page = dir.join("probe.html");
    let probe = "<!DOCTYPE html><html><body><script>\
        var n = 0; function done(what) { n++; document.body.dataset[what] = (document.body.dataset[what] || '') + 'x'; }\
        ['http://192.0.2.1/x.png', 'https://rnnc-probe.example/x.png'].forEach(function (u) {\
          var i = new Image(); i.onload = function () { done('loaded'); }; i.onerror = function () { done('failed'); }; i.src = u; });\
        </script></body></html>";
    std::fs::write(&page, probe).expect("write probe");
    let dom = dump_dom(&browser, &page, &dir);
    assert_eq!(body_attr(&dom, "data-loaded"), None, "a remote load succeeded: {dom}");
    assert_eq!(body_attr(&dom, "data-failed").as_deref(), Some("xx"), "both remote loads must fail fast: {dom}");
}

#[test]
fn hostile_names_are_escaped() {
    let mut rec = synthetic(0, 0.5, 100.0);
    rec.links[1].name = HOSTILE.into();
    rec.robot = HOSTILE.into();
    rec.joints[0] = HOSTILE.into();
    let title = "</title><script>alert(2)</script> & \"quotes\"";
    let html = to_html(&rec, title);
    assert!(!html.contains("<script>alert"), "injected script in the page");
    assert!(!html.contains("</title><script>"), "title not escaped");
    assert_eq!(html.matches("<script").count(), 3, "only the page's own three script elements");
    assert_eq!(html.matches("</script>").count(), 3);
    assert!(html.contains("&lt;/title&gt;&lt;script&gt;alert(2)&lt;/script&gt; &amp; &quot;quotes&quot;"));
    // 50 frames at 0.01 s: slots 0..=29 of 1/60 s.
    // An injected script would have called alert(), which the page reports in #errors, and
    // would appear as an element of its own in the DOM.
    let Some(dom) = load_and_check(&rec, title, "hostile", 30) else { return };
    assert!(!dom.contains("<script>alert"), "the name became an element");
}

#[test]
fn odd_recordings_do_not_break_the_page() {
    // Broken numbers, missing and extra poses, absurd sizes and a root far away: the page must
    // draw what it can and raise no error.
    let mut rec = synthetic(0, 0.5, 100.0);
    rec.links.push(LinkGeom { name: "huge".into(), shapes: vec![boxed([1e300, 1.0, 1.0], [0.0; 3])] });
    rec.links.push(LinkGeom { name: "nan".into(), shapes: vec![boxed([f64::NAN, 1.0, 1.0], [0.0; 3])] });
    rec.links.push(LinkGeom { name: "empty".into(), shapes: vec![] });
    rec.terrain.push(TerrainBox {
        center: Vector3::new(f64::INFINITY, 0.0, 0.0),
        half: Vector3::repeat(1.0),
        // Not a rotation at all: the page must cope.
        rotation: UnitQuaternion::new_unchecked(Quaternion::new(0.0, 0.0, 0.0, 0.0)),
    });
    for (i, f) in rec.frames.iter_mut().enumerate() {
        match i % 5 {
            0 => f.links[1][3] = f64::NAN,
            1 => f.links.truncate(1),
            2 => f.links.push([1e300, -1e300, 1e300, 0.0, 0.0, 0.0, 0.0]),
            3 => f.links[0] = [1e12, 1e12, 0.7, 1.0, 0.0, 0.0, 0.0],
            _ => f.t = f64::NAN,
        }
        f.cop = Some([f64::NAN, 1e300]);
        f.torso_rpy = [f64::INFINITY, f64::NAN, 1e300];
    }
    // 50 frames at 0.01 s fill the 30 slots of 1/60 s, but every fifth time is NaN and a frame
    // without a time is dropped: frames 4, 9, 14, ... are each the only frame of their slot
    // (slots 2, 5, 8, ...), so 10 slots stay empty and 20 frames are kept.
    let html = to_html(&rec, "odd");
    assert_no_remote_refs(&html);
    load_and_check(&rec, "odd", "odd", 20);
    // The same page in every view and at a late moment.
    let Some(browser) = chromium() else { return };
    for view in ["side", "front", "top"] {
        let dir = scratch(&format!("odd-{view}"));
        let page = dir.join("page.html");
        std::fs::write(&page, &html).expect("write page");
        let url = PathBuf::from(format!("{}#view={view}&t=0.4", page.display()));
        let dom = dump_dom(&browser, &url, &dir);
        assert!(errors(&dom).is_empty(), "view {view}: {}", errors(&dom));
        assert!(body_attr(&dom, "data-drawn").is_some(), "view {view} never drew");
    }
}

#[test]
fn empty_recording_gives_a_page_without_frames() {
    let mut rec = synthetic(0, 0.0, 100.0);
    assert!(rec.frames.is_empty());
    let html = to_html(&rec, "empty");
    assert!(html.contains("\"t\":[]"));
    // The terrain is still drawn.
    load_and_check(&rec, "empty", "empty", 0);
    rec.terrain.clear();
    rec.links.clear();
    let html = to_html(&rec, "");
    assert!(html.starts_with("<!DOCTYPE html>"));
}

#[test]
fn replay_of_a_long_run_stays_small() {
    // 20 s of a 21-link robot at 200 Hz: 4000 frames, of which 1200 are kept.
    let rec = synthetic(18, 20.0, 200.0);
    assert_eq!(rec.links.len(), 21);
    let html = to_html(&rec, "long");
    eprintln!("replay of 20 s, 21 links, 200 Hz: {} bytes", html.len());
    std::fs::write(scratch("long").join("page.html"), &html).expect("write page");
    assert!(html.len() < 3_000_000, "{} bytes", html.len());
    assert!(html.contains("\"t\":[0,0.02,0.035,"), "thinned to 60 frames a second, times to 0.1 ms");
}

#[test]
fn svg_plot_has_a_line_per_series_and_labelled_axes() {
    let rec = synthetic(0, 2.0, 100.0);
    let svg = to_svg(&rec).expect("a plot");
    // Kept for a look: target/tmp/replay/svg/plot.svg.
    std::fs::write(scratch("svg").join("plot.svg"), &svg).expect("write svg");
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(200)]);
    assert!(svg.trim_end().ends_with("</svg>"));
    // Two joints, CoP x and y, roll and pitch; the CoP is missing a quarter of each second, so its
    // lines come in two pieces each.
    let lines = svg.matches("<polyline").count() + svg.matches("<path").count();
    assert!(lines >= 2 + 2 * 2 + 2, "{lines} lines");
    for text in [
        "time (s)",
        "angle (rad)",
        "position (cm)",
        "angle (deg)",
        "hip",
        "knee",
        "x (forward)",
        "y (left)",
        "roll",
        "pitch",
    ] {
        assert!(svg.contains(text), "missing {text:?}");
    }
}

#[test]
fn svg_plot_escapes_names_and_handles_many_joints() {
    let mut rec = synthetic(0, 1.0, 50.0);
    let n = 24;
    rec.joints = (0..n).map(|j| format!("{HOSTILE}_{j}")).collect();
    for (i, f) in rec.frames.iter_mut().enumerate() {
        f.angles = (0..n).map(|j| (i as f64 * 0.1 + j as f64).sin()).collect();
        f.angles[3] = f64::NAN;
    }
    let svg = to_svg(&rec).expect("a plot");
    std::fs::write(scratch("svg-many").join("plot.svg"), &svg).expect("write svg");
    assert!(!svg.contains("<script"), "names are escaped");
    assert!(svg.matches("<polyline").count() >= n - 1 + 4);
}

#[test]
fn svg_plot_of_an_empty_recording_is_an_error() {
    let mut rec = synthetic(0, 0.0, 100.0);
    assert!(to_svg(&rec).is_err());
    rec = synthetic(0, 0.01, 100.0);
    assert_eq!(rec.frames.len(), 1);
    let e = to_svg(&rec).expect_err("one frame is not a plot");
    assert!(e.contains("frame"), "{e}");
    assert!(to_svg(&Recording::default()).is_err());
}

#[test]
fn rnnc_run_writes_a_replay_of_hoap1_swaying_that_draws_in_a_browser() {
    // The whole way: `rnnc run ... --robot hoap1 --replay` and `--plot`, then the page in Chromium.
    let dir = scratch("hoap1_sway");
    let (page, svg) = (dir.join("sway.html"), dir.join("sway.svg"));
    let out = Command::new(env!("CARGO_BIN_EXE_rnnc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "circuits/hoap1/sway.rnn", "--robot", "hoap1", "--duration", "3", "--replay"])
        .arg(&page)
        .arg("--plot")
        .arg(&svg)
        .output()
        .expect("run rnnc");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let html = std::fs::read_to_string(&page).expect("the replay page");
    assert_no_remote_refs(&html);
    assert!(html.contains("l_ankle_roll") || html.contains("l_foot"), "the page carries the robot's names");
    let plot = std::fs::read_to_string(&svg).expect("the plot");
    assert!(plot.starts_with("<svg") && plot.contains("l_hip_roll"), "the plot names the joints");
    let Some(browser) = chromium() else { return };
    let dom = dump_dom(&browser, &page, &dir);
    let errs = errors(&dom);
    assert!(errs.is_empty(), "the page reported errors:\n{errs}");
    let drawn: usize = body_attr(&dom, "data-drawn").expect("the page drew").parse().expect("a number");
    // 21 links, several shapes each, plus the pads, the ground and the CoP.
    assert!(drawn > 30, "only {drawn} shapes drawn");
    let frames: usize = body_attr(&dom, "data-frames").expect("frames").parse().expect("a number");
    assert!((170..=190).contains(&frames), "{frames} frames for 3 s at most 60 per second");
}

#[test]
fn the_page_charts_probes_marks_contacts_and_puts_the_cop_on_the_step() {
    let rec = instrumented(2.0, 100.0);
    let html = to_html(&rec, "instrumented");
    assert_no_remote_refs(&html);
    assert!(html.contains("\"reflex.fix\"") && html.contains("\"copz\""), "the probes and CoP heights are embedded");
    let Some(browser) = chromium() else { return };
    // On the step (t = 1.2 s: the first foot only, the CoP at z = 0.04) and on the ground
    // (t = 0.6 s: both feet), in the side view with the fixed and the chase camera.
    for (t, copz, contacts, cam) in [("1.2", "0.0400", "1", "fixed"), ("0.6", "0.0000", "2", "chase")] {
        let dir = scratch(&format!("instrumented-{t}"));
        let page = dir.join("page.html");
        std::fs::write(&page, &html).expect("write page");
        let url = PathBuf::from(format!("{}#view=side&cam={cam}&t={t}", page.display()));
        let dom = dump_dom(&browser, &url, &dir);
        assert!(errors(&dom).is_empty(), "{}", errors(&dom));
        // Rows: the feet's contacts, the torso, and one per probe.
        assert_eq!(body_attr(&dom, "data-charts").as_deref(), Some("5"), "{}", page.display());
        assert_eq!(body_attr(&dom, "data-cursor").as_deref(), Some(format!("{t}00").as_str()), "the cursor follows");
        assert_eq!(body_attr(&dom, "data-copz").as_deref(), Some(copz), "the CoP marker's height at t = {t}");
        assert_eq!(body_attr(&dom, "data-contacts").as_deref(), Some(contacts), "feet marked at t = {t}");
        assert!(dom.contains("class=\"on\" title=\"") || dom.contains("data-cam"), "the camera buttons exist");
    }
}

/// An HTML page around an SVG that measures every text of it in the browser: how many there are,
/// which lie outside the picture (clipped), and which overlap another text.
fn svg_probe_page(svg: &str) -> String {
    format!(
        "<!DOCTYPE html><html><body style=\"margin:0\"><div id=\"svg\">{svg}</div><script>\
         var s = document.querySelector('#svg svg'), W = s.width.baseVal.value, H = s.height.baseVal.value;\
         var texts = Array.prototype.slice.call(s.querySelectorAll('text')).filter(function (t) {{ return t.textContent.trim() !== ''; }});\
         var boxes = texts.map(function (t) {{ var b = t.getBBox(); var m = t.getCTM(); \
           var p = s.createSVGPoint(); p.x = b.x; p.y = b.y; var a = p.matrixTransform(m); p.x = b.x + b.width; p.y = b.y + b.height; var c = p.matrixTransform(m);\
           return {{ x0: Math.min(a.x, c.x), y0: Math.min(a.y, c.y), x1: Math.max(a.x, c.x), y1: Math.max(a.y, c.y), t: t.textContent }}; }});\
         var outside = boxes.filter(function (b) {{ return b.x0 < -0.5 || b.y0 < -0.5 || b.x1 > W + 0.5 || b.y1 > H + 0.5; }});\
         var overlaps = [];\
         for (var i = 0; i < boxes.length; i++) for (var j = i + 1; j < boxes.length; j++) {{\
           var a = boxes[i], b = boxes[j];\
           var ox = Math.min(a.x1, b.x1) - Math.max(a.x0, b.x0), oy = Math.min(a.y1, b.y1) - Math.max(a.y0, b.y0);\
           if (ox > 1 && oy > 2) overlaps.push(a.t + ' / ' + b.t); }}\
         document.body.dataset.texts = String(boxes.length);\
         document.body.dataset.outside = outside.map(function (b) {{ return b.t; }}).join('|');\
         document.body.dataset.overlaps = overlaps.join('|');\
         document.body.dataset.width = String(W);\
         </script></body></html>"
    )
}

#[test]
fn the_plot_has_every_panel_and_no_label_is_clipped_or_overlapping() {
    // A 2 s stand and a 60 s walk (the detail window then shows its last 6 s before the fall).
    for (seconds, fall) in [(2.0, None), (60.0, Some(41.0))] {
        let rec = instrumented(seconds, 200.0);
        let opts = Options { title: "circuits/x.rnn on stick".into(), fall };
        let svg = to_svg_with(&rec, &opts).expect("a plot");
        for panel in [
            "Torso attitude",
            "Base height",
            "Forward speed",
            "Gait diagram",
            "Foot normal forces",
            "CoP in the stance foot",
            "CoP on the stance sole",
            "Left leg: joint angles",
            "Probed neurons (3 of 3)",
            "reflex.cop",
            "reflex.fix",
            "osc.phase",
            "left foot",
            "right foot",
            "time (s)",
            "angle (deg)",
            "angle (rad)",
            "force (N)",
            "speed (m/s)",
            "height (m)",
            "position (cm)",
        ] {
            assert!(svg.contains(panel), "{seconds} s: no {panel:?}");
        }
        if fall.is_some() {
            assert!(
                svg.contains("fell at 41.00 s") && svg.contains("t = 36.00"),
                "the detail window ends a second after the fall"
            );
        }
        let Some(browser) = chromium() else { return };
        if fall.is_none() {
            // The control experiment: the measuring page does see a clipped and an overlapping label.
            let bad = "<svg width=\"300\" height=\"100\" xmlns=\"http://www.w3.org/2000/svg\">\
                <text x=\"10\" y=\"40\" font-size=\"14\">first label</text><text x=\"20\" y=\"42\" font-size=\"14\">second</text>\
                <text x=\"260\" y=\"80\" font-size=\"14\">cut off here</text></svg>";
            let dir = scratch("svg-check-control");
            let page = dir.join("page.html");
            std::fs::write(&page, svg_probe_page(bad)).expect("write page");
            let dom = dump_dom(&browser, &page, &dir);
            assert_eq!(body_attr(&dom, "data-outside").as_deref(), Some("cut off here"), "{dom}");
            assert_eq!(body_attr(&dom, "data-overlaps").as_deref(), Some("first label / second"), "{dom}");
        }
        let dir = scratch(&format!("svg-check-{seconds}"));
        std::fs::write(dir.join("plot.svg"), &svg).expect("write svg");
        let page = dir.join("page.html");
        std::fs::write(&page, svg_probe_page(&svg)).expect("write page");
        let dom = dump_dom(&browser, &page, &dir);
        let texts: usize = body_attr(&dom, "data-texts").expect("the page measured").parse().expect("a number");
        assert!(texts > 100, "{texts} texts");
        assert_eq!(body_attr(&dom, "data-width").as_deref(), Some("1400"), "the full page width");
        assert_eq!(
            body_attr(&dom, "data-outside").as_deref(),
            Some(""),
            "{seconds} s: clipped labels ({})",
            page.display()
        );
        assert_eq!(
            body_attr(&dom, "data-overlaps").as_deref(),
            Some(""),
            "{seconds} s: overlapping labels ({})",
            page.display()
        );
    }
}
