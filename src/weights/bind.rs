//! Binding a weights file's tensors to a circuit's params: names (`lstm/kernel` is
//! `lstm.kernel`), shapes checked exactly, values finite; and the circuit's param arrays as
//! tensors again (`trained.npz`).

use super::count::shape_text;
use super::error::CODE;
use super::{Tensor, read};
use crate::diag::{Diag, Diags};
use crate::ir::{Array, ArrayKind, Circuit, Override};
use std::collections::HashMap;
use std::path::Path;

/// The most diagnostics one weights file gives.
const MAX_ERRORS: usize = 20;

/// The circuit's name for a tensor's: Keras's `/` separators become dots.
pub fn circuit_name(tensor: &str) -> String {
    tensor.replace('/', ".")
}

/// The file's name for a circuit name: dots become Keras's `/`.
pub fn file_name(circuit: &str) -> String {
    circuit.replace('.', "/")
}

/// The shape that fits `want` when `got` has another one: the help of a mismatch.
fn shape_help(got: &[usize], want: &[usize]) -> String {
    let mut help = format!("save the array with shape {}", shape_text(want));
    let transposed: Vec<usize> = got.iter().rev().copied().collect();
    if got.len() == 2 && transposed == want {
        help.push_str(&format!(
            "; the file's {} is its transpose: it may be in PyTorch's (out, in) layout, where rnnc and Keras use (in, out): save `w.T` (docs/language.md, \"Weights files\")",
            shape_text(got)
        ));
    } else if got.iter().product::<usize>() == want.iter().product::<usize>() {
        help.push_str(&format!(
            "; it has the right number of elements: `w.reshape({})` if its order is row-major",
            want.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")
        ));
    }
    help
}

/// The first non-finite value of `data`: its flat index and value.
fn non_finite(data: &[f64]) -> Option<(usize, f64)> {
    data.iter().position(|v| !v.is_finite()).map(|k| (k, data[k]))
}

/// The overrides that set the params named by `tensors` (read from `file`, which the messages
/// name). A tensor names a param array (its shape must be the declared one exactly; elements in
/// row-major order) or a scalar param (shape `()` or `(1,)`). Params not in the file keep their
/// defaults. Every tensor that names nothing, names neurons, has the wrong shape or a value that
/// is not finite is a diagnostic.
pub fn overrides(circuit: &Circuit, tensors: &[Tensor], file: &str) -> Result<Vec<Override>, Vec<Diag>> {
    let mut diags = Diags::new(MAX_ERRORS);
    let mut out = Vec::with_capacity(tensors.iter().map(|t| t.data.len()).sum());
    let mut seen: HashMap<String, &str> = HashMap::new();
    for t in tensors {
        let name = circuit_name(&t.name);
        if let Some(first) = seen.insert(name.clone(), &t.name) {
            diags.push(
                Diag::error(CODE, format!("`{file}`: the arrays `{first}` and `{}` both name `{name}`", t.name))
                    .help("keep one of them in the file"),
            );
            continue;
        }
        let at = |k: usize, what: String| {
            Diag::error(CODE, format!("`{file}`: the array `{}` holds {} at flat index {k}{what}", t.name, t.data[k]))
                .help("weights must be finite numbers: check how the file was made")
        };
        if let Some(a) = circuit.array(&name) {
            if a.kind == ArrayKind::Neuron {
                diags.push(neurons(file, &t.name, &name, Some(a)));
                continue;
            }
            if t.shape != a.shape {
                diags.push(mismatch(file, t, a));
                continue;
            }
            if let Some((k, _)) = non_finite(&t.data) {
                diags.push(at(k, format!(" (element `{}`)", a.element_name(k))));
                continue;
            }
            out.extend(t.data.iter().enumerate().map(|(k, &v)| Override::Param(a.first + k, v)));
        } else if let Some(p) = circuit.param(&name) {
            if !(t.shape.is_empty() || t.shape == [1]) {
                diags.push(
                    Diag::error(
                        CODE,
                        format!(
                            "`{file}`: the array `{}` has shape {}, but `{name}` is a scalar param",
                            t.name,
                            shape_text(&t.shape)
                        ),
                    )
                    .label(circuit.params[p].span, "declared here, a scalar")
                    .help("save a scalar param as shape () or (1,)"),
                );
                continue;
            }
            match t.data.first() {
                Some(v) if !v.is_finite() => {
                    diags.push(at(0, String::new()));
                }
                Some(&v) => out.push(Override::Param(p, v)),
                None => {}
            }
        } else if let Some(n) = circuit.neuron(&name) {
            let d = neurons(file, &t.name, &name, None);
            diags.push(d.label(circuit.neurons[n].span, "declared here, a neuron"));
        } else if !diags.is_full() {
            diags.push(unknown(circuit, file, &t.name, &name));
        } else {
            diags.push(Diag::error(CODE, format!("`{file}`: the array `{}` names nothing in the circuit", t.name)));
        }
    }
    if diags.is_empty() { Ok(out) } else { Err(diags.finish()) }
}

fn neurons(file: &str, tensor: &str, name: &str, array: Option<&Array>) -> Diag {
    let what = if array.is_some() { "neuron array" } else { "neuron" };
    let d = Diag::error(
        CODE,
        format!("`{file}`: the array `{tensor}` names the {what} `{name}`; weights bind params, not neurons"),
    )
    .help("set initial values with `--set NAME=VALUE`, and drop this array from the file");
    match array {
        Some(a) => d.label(a.span, format!("declared {} here, neurons", shape_text(&a.shape))),
        None => d,
    }
}

fn mismatch(file: &str, t: &Tensor, a: &Array) -> Diag {
    Diag::error(
        CODE,
        format!(
            "`{file}`: the array `{}` has shape {}, but `{}` is declared {}",
            t.name,
            shape_text(&t.shape),
            a.name,
            shape_text(&a.shape)
        ),
    )
    .label(a.span, format!("declared {} here", shape_text(&a.shape)))
    .help(shape_help(&t.shape, &a.shape))
}

fn unknown(circuit: &Circuit, file: &str, tensor: &str, name: &str) -> Diag {
    let keras = tensor.contains('/');
    let shown = |n: &str| if keras { file_name(n) } else { n.to_string() };
    let arrays: Vec<&Array> = circuit.arrays.iter().filter(|a| a.kind == ArrayKind::Param).collect();
    // Candidates: the param arrays and the params that are no array's elements.
    let mut in_array = vec![false; circuit.params.len()];
    for a in &arrays {
        for slot in in_array.iter_mut().skip(a.first).take(a.len()) {
            *slot = true;
        }
    }
    let scalars: Vec<&str> =
        circuit.params.iter().enumerate().filter(|(i, _)| !in_array[*i]).map(|(_, p)| p.name.as_str()).collect();
    let candidates = arrays.iter().map(|a| a.name.as_str()).chain(scalars.iter().copied());
    let mut help = match crate::suggest::suggest(name, candidates) {
        Some(s) => format!("did you mean `{}`? ", shown(&s)),
        None => String::new(),
    };
    const FEW: usize = 6;
    if arrays.is_empty() {
        let list: Vec<String> = scalars.iter().take(FEW).map(|n| format!("`{}`", shown(n))).collect();
        if list.is_empty() {
            help.push_str("the circuit has no params");
        } else {
            let more = if scalars.len() > FEW { format!(" and {} more", scalars.len() - FEW) } else { String::new() };
            help.push_str(&format!("the circuit has no param arrays; its params are {}{more}", list.join(", ")));
        }
    } else {
        let list: Vec<String> =
            arrays.iter().take(FEW).map(|a| format!("`{}` {}", shown(&a.name), shape_text(&a.shape))).collect();
        let more = if arrays.len() > FEW { format!(" and {} more", arrays.len() - FEW) } else { String::new() };
        help.push_str(&format!("the circuit's param arrays are {}{more}", list.join(", ")));
    }
    Diag::error(CODE, format!("`{file}`: the array `{tensor}` names nothing in circuit `{}`", circuit.name)).help(help)
}

/// Reads the weights file at `path` and binds it to `circuit` ([`read`], then [`overrides`]).
pub fn load(circuit: &Circuit, path: &Path) -> Result<Vec<Override>, Vec<Diag>> {
    let tensors = read(path).map_err(|e| vec![e.to_diag()])?;
    overrides(circuit, &tensors, &path.display().to_string())
}

/// The circuit's param arrays as tensors in Keras naming (`lstm/kernel`), their elements taken
/// from `params` (a value per [`ParamId`](crate::ir::ParamId), as [`crate::ir::Bound::params`]).
pub fn trained(circuit: &Circuit, params: &[f64]) -> Vec<Tensor> {
    circuit
        .arrays
        .iter()
        .filter(|a| a.kind == ArrayKind::Param)
        .map(|a| Tensor {
            name: file_name(&a.name),
            shape: a.shape.clone(),
            data: (a.first..a.first + a.len()).map(|p| params.get(p).copied().unwrap_or(f64::NAN)).collect(),
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::ir::{Expr, Param};
    use crate::source::Span;

    /// A circuit of param arrays (each a row of `(name, shape)`), unrolled as sema will: one
    /// param per element, consecutive ids, row-major, named `name[i][j]`; then a scalar `tau`.
    pub(crate) fn with_arrays(arrays: &[(&str, &[usize])]) -> Circuit {
        let mut c = Circuit { name: "net".into(), ..Circuit::default() };
        let zero = c.exprs.push(Expr::Const(0.0));
        for (i, (name, shape)) in arrays.iter().enumerate() {
            let a = Array {
                name: name.to_string(),
                kind: ArrayKind::Param,
                shape: shape.to_vec(),
                first: c.params.len(),
                span: Span::new(0, 10 * i, 10 * i + name.len()),
            };
            for k in 0..a.len() {
                c.params.push(Param { name: a.element_name(k), value: zero, span: a.span });
            }
            c.arrays.push(a);
        }
        c
    }

    fn t(name: &str, shape: &[usize], data: Vec<f64>) -> Tensor {
        Tensor { name: name.into(), shape: shape.to_vec(), data }
    }

    fn lstm() -> Circuit {
        let mut c = with_arrays(&[("lstm.kernel", &[2, 3]), ("lstm.bias", &[3])]);
        let one = c.exprs.push(Expr::Const(1.0));
        c.params.push(Param { name: "tau".into(), value: one, span: Span::new(0, 100, 103) });
        c
    }

    #[test]
    fn keras_names_bind_arrays_row_major_and_scalars() {
        let c = lstm();
        let k: Vec<f64> = (0..6).map(f64::from).collect();
        let ts = [t("lstm/kernel", &[2, 3], k), t("tau", &[], vec![0.5])];
        let o = overrides(&c, &ts, "w.npz").unwrap();
        assert_eq!(o.len(), 7);
        let b = c.bind(&o).unwrap();
        assert_eq!(&b.params[..6], &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(c.params[5].name, "lstm.kernel[1][2]");
        // Not in the file: the bias keeps its defaults.
        assert_eq!(&b.params[6..9], &[0.0; 3]);
        assert_eq!(b.params[9], 0.5);
        // A scalar may also be (1,).
        assert!(overrides(&c, &[t("tau", &[1], vec![2.0])], "w.npz").is_ok());
    }

    #[test]
    fn a_shape_mismatch_points_at_the_declaration() {
        let c = lstm();
        let e = overrides(&c, &[t("lstm/kernel", &[3, 2], vec![0.0; 6])], "w.npz").unwrap_err();
        assert_eq!(e.len(), 1);
        assert_eq!(
            e[0].message,
            "`w.npz`: the array `lstm/kernel` has shape [3, 2], but `lstm.kernel` is declared [2, 3]"
        );
        assert_eq!(e[0].labels[0].message, "declared [2, 3] here");
        assert_eq!(e[0].labels[0].span, c.arrays[0].span);
        let help = e[0].help.as_deref().unwrap();
        assert!(help.starts_with("save the array with shape [2, 3]") && help.contains("PyTorch"), "{help}");
        let e = overrides(&c, &[t("lstm/kernel", &[6], vec![0.0; 6])], "w.npz").unwrap_err();
        assert!(e[0].help.as_deref().unwrap().contains("w.reshape(2, 3)"), "{:?}", e[0].help);
        let e = overrides(&c, &[t("tau", &[2], vec![0.0; 2])], "w.npz").unwrap_err();
        assert!(e[0].message.contains("is a scalar param"), "{}", e[0].message);
    }

    #[test]
    fn unknown_names_suggest_and_list_the_arrays() {
        let c = lstm();
        let e = overrides(&c, &[t("lstm/kernal", &[2, 3], vec![0.0; 6])], "w.npz").unwrap_err();
        let help = e[0].help.as_deref().unwrap();
        assert!(help.starts_with("did you mean `lstm/kernel`?"), "{help}");
        assert!(help.contains("`lstm/kernel` [2, 3], `lstm/bias` [3]"), "{help}");
        assert!(e[0].message.contains("names nothing in circuit `net`"));
        // Without arrays the scalar params are listed.
        let mut s = Circuit { name: "s".into(), ..Circuit::default() };
        let z = s.exprs.push(Expr::Const(0.0));
        s.params.push(Param { name: "gain".into(), value: z, span: Span::default() });
        let e = overrides(&s, &[t("w", &[], vec![1.0])], "w.npz").unwrap_err();
        assert_eq!(e[0].help.as_deref(), Some("the circuit has no param arrays; its params are `gain`"));
    }

    #[test]
    fn neurons_duplicates_and_non_finite_values_are_errors() {
        let mut c = lstm();
        c.arrays.push(Array {
            name: "h".into(),
            kind: ArrayKind::Neuron,
            shape: vec![2],
            first: 0,
            span: Span::default(),
        });
        let e = overrides(&c, &[t("h", &[2], vec![0.0; 2])], "w.npz").unwrap_err();
        assert!(e[0].message.ends_with("weights bind params, not neurons"), "{}", e[0].message);
        let mut k = vec![0.0; 6];
        k[4] = f64::NAN;
        let e = overrides(&c, &[t("lstm/kernel", &[2, 3], k)], "w.npz").unwrap_err();
        assert_eq!(
            e[0].message,
            "`w.npz`: the array `lstm/kernel` holds NaN at flat index 4 (element `lstm.kernel[1][1]`)"
        );
        let e = overrides(&c, &[t("tau", &[], vec![f64::INFINITY])], "w.npz").unwrap_err();
        assert!(e[0].message.contains("holds inf at flat index 0"), "{}", e[0].message);
        let e = overrides(&c, &[t("lstm/bias", &[3], vec![0.0; 3]), t("lstm.bias", &[3], vec![0.0; 3])], "w.npz")
            .unwrap_err();
        assert!(e[0].message.contains("both name `lstm.bias`"), "{}", e[0].message);
    }

    #[test]
    fn trained_arrays_come_back_in_keras_naming() {
        let c = lstm();
        let params: Vec<f64> = (0..10).map(f64::from).collect();
        let ts = trained(&c, &params);
        assert_eq!(ts[0], t("lstm/kernel", &[2, 3], vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]));
        assert_eq!(ts[1], t("lstm/bias", &[3], vec![6.0, 7.0, 8.0]));
        // And they bind again.
        let b = c.bind(&overrides(&c, &ts, "trained.npz").unwrap()).unwrap();
        assert_eq!(&b.params[..9], &params[..9]);
    }

    #[test]
    fn binding_46412_values_is_quick() {
        let c = with_arrays(&[
            ("lstm.kernel", &[12, 400]),
            ("lstm.recurrent_kernel", &[100, 400]),
            ("lstm.bias", &[400]),
            ("dense.kernel", &[100, 12]),
            ("dense.bias", &[12]),
        ]);
        let params: Vec<f64> = (0..c.params.len()).map(|i| i as f64 * 1e-3).collect();
        let ts = trained(&c, &params);
        let t0 = std::time::Instant::now();
        let o = overrides(&c, &ts, "w.npz").unwrap();
        let b = c.bind(&o).unwrap();
        assert_eq!(b.params, params);
        assert!(t0.elapsed().as_secs_f64() < 5.0, "{:?}", t0.elapsed());
    }
}
