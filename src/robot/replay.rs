//! The replay of a run as one self-contained HTML page: the recording as JSON and a small canvas
//! renderer (in `replay.html`) that animates it.
//!
//! The page needs nothing from the network: no CDN, no web fonts, no images; a Content Security
//! Policy in the page forbids every load that is not inline, so a mistake shows up as an error
//! rather than as a page that silently works only online.

use serde_json::{Map, Value, json};

use super::model::{Geometry, Pose, Shape};
use super::record::{Frame, Recording, TerrainBox};

/// The page with `@@NAME@@` holes: filled by [`to_html`].
const TEMPLATE: &str = include_str!("replay.html");

/// At most this many frames per second of run time go into the page by default: more only makes
/// the file bigger, since a screen shows no more than about 60 pictures a second anyway.
pub const MAX_FRAMES_PER_SECOND: f64 = 60.0;

/// Significant digits kept for every number in the page: 5 digits put a 10 m walk to the
/// millimetre, and each digit dropped saves about a tenth of the file.
const DIGITS: usize = 5;

/// Times are kept to this many decimals (0.1 ms) instead: a long run's times would otherwise lose
/// whole frames to rounding.
const TIME_DECIMALS: i32 = 4;

/// The replay of `rec` as a complete HTML document titled `title`.
///
/// The page shows the robot's links and the terrain in a 3D view (drag to orbit, wheel to zoom) or
/// orthographic side, front and top views, with a time slider, play/pause, playback speed, a
/// camera that follows the robot (or turns with it, or stays put), the centre of pressure on the
/// contact surface and the feet in contact. Under the slider, charts of the feet's contacts, the
/// torso's roll and pitch and every probed neuron, with a cursor at the current time (a click
/// there seeks). At most [`MAX_FRAMES_PER_SECOND`] frames per
/// second of run time are embedded ([`to_html_at`] takes fewer). Any recording is accepted,
/// including one without frames (the page then shows the terrain only); numbers that are not
/// finite become gaps.
///
/// The address can choose the view, camera and moment: `page.html#view=side&cam=fixed&t=1.5`
/// (views `persp`, `side`, `front`, `top`; cameras `follow`, `chase`, `fixed`), e.g. for a
/// screenshot with `chromium --headless --screenshot`.
///
/// For tests, the page reports what it did: after the first picture `<body>` carries
/// `data-drawn` (shapes drawn) and `data-frames` (frames embedded), and after every picture
/// `data-charts` (chart rows), `data-cursor` (the time under the charts' cursor, s), `data-copz`
/// (the height the CoP marker is drawn at, m, or `none`) and `data-contacts` (feet marked in
/// contact); script errors are written into `<pre id="errors">`.
pub fn to_html(rec: &Recording, title: &str) -> String {
    to_html_at(rec, title, MAX_FRAMES_PER_SECOND)
}

/// [`to_html`] with at most `fps` frames per second of run time, so that a long run's page stays
/// small (a two-minute walk at 15 frames a second is about a quarter of its 60-frame page). A
/// rate that is not positive, or above [`MAX_FRAMES_PER_SECOND`], means that maximum.
pub fn to_html_at(rec: &Recording, title: &str, fps: f64) -> String {
    let fps = if fps > 0.0 { fps.min(MAX_FRAMES_PER_SECOND) } else { MAX_FRAMES_PER_SECOND };
    let data = json_for_script(&data_json(rec, title, fps));
    let heading = if rec.robot.is_empty() { title.to_string() } else { format!("{title} — {}", rec.robot) };
    let mut out = String::with_capacity(TEMPLATE.len() + data.len() + 256);
    // The template alternates literal text and hole names: "text@@NAME@@text@@NAME@@text".
    for (i, piece) in TEMPLATE.split("@@").enumerate() {
        if i % 2 == 0 {
            out.push_str(piece);
            continue;
        }
        match piece {
            "TITLE" => out.push_str(&escape_html(title)),
            "HEADING" => out.push_str(&escape_html(&heading)),
            "DATA" => out.push_str(&data),
            // An unknown hole is a bug in the template, not in the user's data: keep it visible.
            other => {
                out.push_str("@@");
                out.push_str(other);
                out.push_str("@@");
            }
        }
    }
    out
}

/// The indices of the frames that go into the page: the first frame of every 1/`fps` s slot, so
/// playback stays smooth while a 200 Hz run shrinks to `fps` frames a second.
fn kept_frames(frames: &[Frame], fps: f64) -> Vec<usize> {
    let Some(first) = frames.first() else { return Vec::new() };
    let t0 = first.t;
    let mut kept = Vec::new();
    let mut last_slot: Option<i64> = None;
    for (i, f) in frames.iter().enumerate() {
        // The small bias keeps a frame that sits exactly on a slot boundary (t = k/fps computed
        // as k*dt) in that slot rather than in the one before. `as` saturates and maps NaN to 0,
        // so a broken time cannot panic; it only merges into a neighbouring slot.
        let slot = ((f.t - t0) * fps + 1e-6).floor() as i64;
        if last_slot.is_none_or(|s| slot > s) {
            kept.push(i);
            last_slot = Some(slot);
        }
    }
    kept
}

/// Everything the page's script reads, as one JSON value.
///
/// Frames are stored column-wise (`t`, `p`, `rpy`, `cop`, `copz`, `touch` arrays of the same
/// length, and a `v` array per probe) and link poses flattened to 7 numbers per link, which keeps
/// the file about half the size of one object per frame.
fn data_json(rec: &Recording, title: &str, fps: f64) -> Value {
    let kept = kept_frames(&rec.frames, fps);
    let frames: Vec<&Frame> = kept.iter().filter_map(|&i| rec.frames.get(i)).collect();
    let mut m = Map::new();
    m.insert("title".into(), title.into());
    m.insert("robot".into(), rec.robot.as_str().into());
    m.insert("links".into(), rec.links.iter().map(|l| link_json(&l.name, &l.shapes)).collect());
    m.insert("terrain".into(), rec.terrain.iter().map(terrain_json).collect());
    m.insert("joints".into(), rec.joints.iter().map(|j| Value::from(j.as_str())).collect());
    m.insert("t".into(), frames.iter().map(|f| round_decimals(f.t, TIME_DECIMALS)).collect());
    m.insert("p".into(), frames.iter().map(|f| nums(f.links.iter().flatten())).collect());
    // Yaw is kept too: the HUD shows it, and it costs one number a frame.
    m.insert("rpy".into(), frames.iter().map(|f| nums(&f.torso_rpy)).collect());
    m.insert("cop".into(), frames.iter().map(|f| f.cop.map_or(Value::Null, |c| nums(&c))).collect());
    // The height of the contact surface under the CoP: the marker sits on a stair's tread.
    m.insert("copz".into(), frames.iter().map(|f| f.cop_z.map_or(Value::Null, num)).collect());
    m.insert("feet".into(), rec.feet.iter().map(|f| json!({ "name": f.name, "link": f.link })).collect());
    // Which feet touch, one bit per foot (foot k is bit k): one small number a frame.
    m.insert(
        "touch".into(),
        frames
            .iter()
            .map(|f| {
                let bits = f.touching.iter().take(52).enumerate().filter(|(_, t)| **t).map(|(k, _)| 1u64 << k);
                Value::from(bits.sum::<u64>())
            })
            .collect(),
    );
    m.insert(
        "probes".into(),
        rec.probes
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let v: Vec<Value> = frames.iter().map(|f| f.probes.get(k).map_or(Value::Null, |&v| num(v))).collect();
                json!({ "name": name, "v": v })
            })
            .collect(),
    );
    Value::Object(m)
}

/// One link: its name and shapes, each shape's origin as `[x, y, z, qw, qx, qy, qz]` so the page
/// composes poses with one quaternion product instead of three rotations.
fn link_json(name: &str, shapes: &[Shape]) -> Value {
    let shapes: Vec<Value> = shapes.iter().map(shape_json).collect();
    let mut m = Map::new();
    m.insert("name".into(), name.into());
    m.insert("shapes".into(), shapes.into());
    Value::Object(m)
}

fn shape_json(s: &Shape) -> Value {
    let mut m = Map::new();
    match s.geometry {
        Geometry::Box { size } => {
            m.insert("k".into(), "box".into());
            m.insert("s".into(), nums(&size));
        }
        Geometry::Sphere { radius } => {
            m.insert("k".into(), "sphere".into());
            m.insert("r".into(), num(radius));
        }
        Geometry::Cylinder { radius, length } => {
            m.insert("k".into(), "cylinder".into());
            m.insert("r".into(), num(radius));
            m.insert("l".into(), num(length));
        }
    }
    m.insert("o".into(), nums(&pose7(&s.origin)));
    Value::Object(m)
}

fn terrain_json(b: &TerrainBox) -> Value {
    let mut m = Map::new();
    m.insert("c".into(), nums(b.center.iter()));
    m.insert("h".into(), nums(b.half.iter()));
    let q = b.rotation;
    m.insert("q".into(), nums(&[q.w, q.i, q.j, q.k]));
    Value::Object(m)
}

/// A URDF pose as translation and unit quaternion `[x, y, z, qw, qx, qy, qz]`, the layout of
/// [`Frame::links`].
fn pose7(p: &Pose) -> [f64; 7] {
    let q = p.isometry().rotation;
    [p.xyz[0], p.xyz[1], p.xyz[2], q.w, q.i, q.j, q.k]
}

/// `v` to [`DIGITS`] significant digits as a JSON number; not-finite values become `null`, which
/// the page treats as "unknown" (it skips the link or marker) instead of failing to parse.
fn num(v: f64) -> Value {
    if !v.is_finite() {
        return Value::Null;
    }
    // Below a micrometre (or a millionth of a quaternion) nothing is visible; writing 0 saves
    // the exponent digits of values that are rounding noise.
    if v.abs() < 1e-6 {
        return Value::from(0);
    }
    // Printing in scientific notation rounds to significant digits exactly; parsing gives the
    // double nearest that decimal, which serde_json (ryu) prints back in its shortest form.
    let rounded = format!("{v:.prec$e}", prec = DIGITS - 1).parse::<f64>().unwrap_or(v);
    integral_or_float(rounded)
}

/// Numbers as a JSON array, each rounded as by [`num`].
fn nums<'a>(vs: impl IntoIterator<Item = &'a f64>) -> Value {
    Value::Array(vs.into_iter().map(|&v| num(v)).collect())
}

/// `v` to `decimals` places after the point, as a JSON number (`null` when not finite).
fn round_decimals(v: f64, decimals: i32) -> Value {
    if !v.is_finite() {
        return Value::Null;
    }
    let scale = 10f64.powi(decimals);
    integral_or_float((v * scale).round() / scale)
}

/// Whole numbers are written without ".0" (quaternion 1s and 0s are common).
fn integral_or_float(v: f64) -> Value {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        // Exact: `v` is a whole number well inside i64's range.
        Value::from(v as i64)
    } else {
        Value::from(v)
    }
}

/// JSON text that is safe inside `<script type="application/json">`: `<`, `>` and `&` only ever
/// occur inside JSON strings, where `\u003c` etc. mean the same, so no `</script>` or `<!--` can
/// end or confuse the script element; U+2028/2029 are escaped too so the text is also valid JS.
fn json_for_script(v: &Value) -> String {
    let text = v.to_string();
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            '\u{2028}' => out.push_str("\\u2028"),
            '\u{2029}' => out.push_str("\\u2029"),
            c => out.push(c),
        }
    }
    out
}

/// Text safe as HTML element content and attribute values.
fn escape_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(t: f64) -> Frame {
        Frame {
            t,
            links: vec![[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]],
            angles: vec![],
            targets: vec![],
            sensors: vec![],
            cop: None,
            torso_rpy: [0.0; 3],
            ..Frame::default()
        }
    }

    #[test]
    fn numbers_keep_five_significant_digits() {
        assert_eq!(num(0.123456789).to_string(), "0.12346");
        assert_eq!(num(-12.345678).to_string(), "-12.346");
        assert_eq!(num(1.0).to_string(), "1");
        assert_eq!(num(1e-9).to_string(), "0");
        assert_eq!(num(f64::NAN), Value::Null);
        assert_eq!(round_decimals(1.23456, 4).to_string(), "1.2346");
    }

    #[test]
    fn frames_are_thinned_to_sixty_a_second() {
        let frames: Vec<Frame> = (0..1000).map(|i| frame(i as f64 * 0.005)).collect(); // 200 Hz, 5 s
        let kept = kept_frames(&frames, MAX_FRAMES_PER_SECOND);
        assert_eq!(kept.len(), 300);
        assert_eq!(kept[0], 0);
        let slow: Vec<Frame> = (0..50).map(|i| frame(i as f64 * 0.1)).collect(); // 10 Hz: all kept
        assert_eq!(kept_frames(&slow, MAX_FRAMES_PER_SECOND).len(), 50);
        assert!(kept_frames(&[], MAX_FRAMES_PER_SECOND).is_empty());
        // A lower rate keeps one frame per slot of its own: 15 a second, every 0.0667 s.
        let kept = kept_frames(&frames, 15.0);
        assert_eq!(kept.len(), 75);
        assert!(kept.windows(2).all(|w| (frames[w[1]].t - frames[w[0]].t - 1.0 / 15.0).abs() < 0.005 + 1e-9));
    }

    #[test]
    fn rpy_to_quaternion_matches_urdf_order() {
        // A quarter turn of yaw only: q = (cos 45°, 0, 0, sin 45°).
        let q = pose7(&Pose { xyz: [1.0, 2.0, 3.0], rpy: [0.0, 0.0, std::f64::consts::FRAC_PI_2] });
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for (a, b) in q.iter().zip([1.0, 2.0, 3.0, h, 0.0, 0.0, h]) {
            assert!((a - b).abs() < 1e-12, "{q:?}");
        }
    }

    #[test]
    fn script_json_cannot_close_the_script() {
        let s = json_for_script(&Value::from("</script><!-- & \u{2028}"));
        assert!(!s.contains('<') && !s.contains('>') && !s.contains('&'));
        assert_eq!(serde_json::from_str::<Value>(&s).ok(), Some(Value::from("</script><!-- & \u{2028}")));
        assert_eq!(escape_html("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
    }
}
