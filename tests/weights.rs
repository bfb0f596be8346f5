//! Weights files: numpy-made fixtures (tests/weights/, written by
//! scripts/make_weight_fixtures.py) read as numpy wrote them, `rnnc run --weights` changing a
//! run as the file says, `rnnc check --info`, and bad files as diagnostics with exit code 1.

mod common;

use common::{Csv, assert_success, rnnc, unwrapped, write_temp};
use rnnc::weights::{Tensor, WeightsError, read, write_npz};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/weights").join(name)
}

fn find<'a>(ts: &'a [Tensor], name: &str) -> &'a Tensor {
    ts.iter().find(|t| t.name == name).unwrap_or_else(|| panic!("no `{name}` in {ts:?}"))
}

#[test]
fn numpy_savez_and_savez_compressed_read() {
    let ts = read(&fixture("scalars.npz")).unwrap();
    assert_eq!(ts.len(), 2);
    assert_eq!((find(&ts, "gain").shape.as_slice(), find(&ts, "gain").data.as_slice()), (&[][..], &[2.5][..]));
    assert_eq!(find(&ts, "osc/bias").shape, [1]);
    assert_eq!(find(&ts, "osc/bias").data, [0.25]);
    let ts = read(&fixture("dtypes.npz")).unwrap();
    for name in ["f8", "f4"] {
        assert_eq!(find(&ts, name).data, [1.5, -2.0], "{name}");
    }
    for name in ["i8", "i4"] {
        assert_eq!(find(&ts, name).data, [7.0, -3.0], "{name}");
    }
    let k = find(&ts, "lstm/kernel");
    assert_eq!((k.shape.as_slice(), k.data.as_slice()), (&[2, 3][..], &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0][..]));
}

#[test]
fn fortran_order_npy_is_row_major_and_big_endian_is_refused() {
    let ts = read(&fixture("fortran.npy")).unwrap();
    assert_eq!(
        ts,
        vec![Tensor { name: "fortran".into(), shape: vec![2, 3], data: vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0] }]
    );
    let e = read(&fixture("big_endian.npy")).unwrap_err();
    assert!(matches!(e, WeightsError::Npy { .. }), "{e:?}");
    let d = e.to_diag();
    assert!(d.message.contains("big-endian") && d.message.contains("big_endian.npy"), "{}", d.message);
    assert!(d.help.unwrap().contains("astype"));
}

#[test]
fn safetensors_read() {
    let ts = read(&fixture("lstm.safetensors")).unwrap();
    assert_eq!(ts.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(), ["lstm/kernel", "lstm/bias"]);
    assert_eq!(ts[0].data, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
    assert_eq!(ts[1].data, [0.5, -0.5, 1.0]);
}

/// Two scalar params, one of an instance: `gain` and `osc.bias`; `y` holds `gain + osc.bias`.
const CIRCUIT: &str = "circuit leak {\n    param bias = 0;\n    output out(0) = 0;\n    out := bias;\n}\n\n\
circuit main {\n    param gain = 1;\n    inst osc = leak();\n    output y(0) = 0;\n    y := gain + osc.out;\n}\n";

fn last_y(out: &std::process::Output) -> f64 {
    let csv = Csv::parse(&String::from_utf8_lossy(&out.stdout));
    *csv.col("y").last().expect("rows")
}

#[test]
fn run_with_weights_sets_the_params_and_set_goes_after() {
    let rnn = write_temp("w.rnn", CIRCUIT);
    let file = rnn.to_str().unwrap();
    let base = rnnc(&["run", file, "--duration", "0.01"]);
    assert_success(&base, "run without weights");
    assert_eq!(last_y(&base), 1.0);
    let w = fixture("scalars.npz");
    let with = rnnc(&["run", file, "--duration", "0.01", "--weights", w.to_str().unwrap()]);
    assert_success(&with, "run --weights");
    assert_eq!(last_y(&with), 2.75);
    let set = rnnc(&["run", file, "--duration", "0.01", "--weights", w.to_str().unwrap(), "--set", "gain=10"]);
    assert_success(&set, "run --weights --set");
    assert_eq!(last_y(&set), 10.25);
    // A file written by rnnc itself binds the same way.
    let own = rnn.with_file_name("own.npz");
    let bytes = write_npz(&[Tensor { name: "gain".into(), shape: vec![1], data: vec![-4.0] }]).unwrap();
    std::fs::write(&own, bytes).unwrap();
    let out = rnnc(&["run", file, "--duration", "0.01", "--weights", own.to_str().unwrap()]);
    assert_success(&out, "run --weights own.npz");
    assert_eq!(last_y(&out), -4.0);
}

#[test]
fn bad_weights_files_fail_with_a_diagnostic_not_a_panic() {
    let rnn = write_temp("w.rnn", CIRCUIT);
    let file = rnn.to_str().unwrap();
    let dir = rnn.parent().unwrap();
    let good = std::fs::read(fixture("scalars.npz")).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("cut.npz", good[..good.len() / 2].to_vec(), "is not a readable .npz (zip) archive"),
        ("text.npz", b"hello".to_vec(), "is not a readable .npz (zip) archive"),
        ("garbage.bin", vec![7; 40], "is not a weights file"),
        ("big_endian.npy", std::fs::read(fixture("big_endian.npy")).unwrap(), "big-endian"),
        ("dtypes.npz", std::fs::read(fixture("dtypes.npz")).unwrap(), "names nothing in circuit `main`"),
    ];
    for (name, bytes, phrase) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let out = rnnc(&["run", file, "--duration", "0.01", "--weights", path.to_str().unwrap()]);
        let stderr = unwrapped(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(stderr.contains("rnnc::weights") && stderr.contains(phrase), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(out.stdout.is_empty(), "{name}: no CSV on failure");
    }
    let out = rnnc(&["run", file, "--weights", dir.join("missing.npz").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(unwrapped(&out.stderr).contains("cannot read the weights file"));
}

#[test]
fn check_info_counts_the_params() {
    let rnn = write_temp("w.rnn", CIRCUIT);
    let out = rnnc(&["check", rnn.to_str().unwrap(), "--info"]);
    assert_success(&out, "check --info");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.ends_with("w.rnn: circuit `main`: 2 params\n"), "{text}");
}

/// A param array's shape mismatch as the user sees it, on a circuit built by hand (sema does not
/// declare arrays yet): the label on the declaration, the PyTorch hint.
#[test]
fn array_shape_mismatch_snapshot() {
    use rnnc::ir::{Array, ArrayKind, Circuit, Expr, Param};
    use rnnc::source::{SourceMap, Span};
    let text = "circuit net {\n    param kernel[12, 4] = 0;\n    param bias[4] = 0;\n}\n";
    let mut map = SourceMap::new();
    let file = map.add("net.rnn", text.to_string());
    let at = |s: &str| {
        let start = text.find(s).unwrap();
        Span::new(file, start, start + s.len())
    };
    let mut c = Circuit { name: "net".into(), ..Circuit::default() };
    let zero = c.exprs.push(Expr::Const(0.0));
    for (name, shape, span) in [("kernel", vec![12, 4], at("kernel")), ("bias", vec![4], at("bias"))] {
        let a = Array { name: name.into(), kind: ArrayKind::Param, shape, first: c.params.len(), span };
        for k in 0..a.len() {
            c.params.push(Param { name: a.element_name(k), value: zero, span });
        }
        c.arrays.push(a);
    }
    let t = Tensor { name: "kernel".into(), shape: vec![4, 12], data: vec![0.0; 48] };
    let diags = rnnc::weights::overrides(&c, &[t], "w.npz").unwrap_err();
    assert_eq!(diags.len(), 1);
    let text = rnnc::diag::render(&diags[0], &map, false);
    assert!(text.contains("declared [12, 4] here") && text.contains("PyTorch"), "{text}");
    insta::assert_snapshot!(text);
}

/// numpy reads what rnnc writes (`trained.npz`): names with `/`, shapes, f64 values. Skipped,
/// with a note, where python3 has no numpy.
#[test]
fn numpy_loads_the_npz_rnnc_writes() {
    let has_numpy =
        std::process::Command::new("python3").args(["-c", "import numpy"]).output().is_ok_and(|o| o.status.success());
    if !has_numpy {
        eprintln!("skipped: python3 with numpy is not available");
        return;
    }
    let path = write_temp("trained.npz", "");
    let ts = [
        Tensor { name: "lstm/kernel".into(), shape: vec![2, 3], data: vec![0.5, 1.0, 1.5, 2.0, 2.5, 3.0] },
        Tensor { name: "gain".into(), shape: vec![], data: vec![-0.125] },
    ];
    std::fs::write(&path, write_npz(&ts).unwrap()).unwrap();
    let script = "import sys, numpy as np\nz = np.load(sys.argv[1])\nfor k in z.files:\n    a = z[k]\n    print(k, a.dtype, a.shape, a.ravel().tolist())\n";
    let out = std::process::Command::new("python3").args(["-c", script, path.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "lstm/kernel float64 (2, 3) [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]\ngain float64 () [-0.125]\n"
    );
}
