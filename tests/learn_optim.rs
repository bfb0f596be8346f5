//! The optimisers (issue 13 §2): the EKF against recursive least squares and the closed-form
//! regularised least-squares solution on linear models, the decoupled EKF against the global
//! one, annealing and forgetting, SGD and L2 against their formulas, and EKF and Adam training
//! circuits through RTRL and BPTT.

use nalgebra::{DMatrix, DVector};
use rnnc::exec::ProgramBackend;
use rnnc::ir::Circuit;
use rnnc::learn::optim::{Adam, Dekf, Ekf, EkfSettings, L2, Optimiser, Schedule, Sgd, node_groups};
use rnnc::learn::{Bptt, InputRows, MeanSquared, Problem, Rtrl, Spec, Wrt};
use rnnc::solve::Method;
use rnnc::source::SourceMap;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn settings(p0: f64, q: f64, r: f64) -> EkfSettings {
    EkfSettings { p0, q: Schedule::Constant(q), r: Schedule::Constant(r), eta: Schedule::Constant(1.0), lambda: 1.0 }
}

/// Regressors (`outputs × n`, row by row) and measurements of one step.
type Step = (Vec<f64>, Vec<f64>);

/// A linear measurement model: `steps` rows of `outputs × n` regressors and noisy measurements
/// of `truth`.
fn linear_data(n: usize, outputs: usize, steps: usize, seed: u64) -> (Vec<f64>, Vec<Step>) {
    let mut rng = Rng(seed);
    let truth: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
    let data = (0..steps)
        .map(|_| {
            let h: Vec<f64> = (0..outputs * n).map(|_| rng.range(-1.0, 1.0)).collect();
            let y: Vec<f64> = (0..outputs)
                .map(|o| (0..n).map(|j| h[o * n + j] * truth[j]).sum::<f64>() + 0.01 * rng.range(-1.0, 1.0))
                .collect();
            (h, y)
        })
        .collect();
    (truth, data)
}

/// The innovation of a linear model at `theta`.
fn innovation(h: &[f64], y: &[f64], theta: &[f64]) -> Vec<f64> {
    let n = theta.len();
    y.iter().enumerate().map(|(o, &yo)| yo - (0..n).map(|j| h[o * n + j] * theta[j]).sum::<f64>()).collect()
}

#[test]
fn ekf_with_q_zero_is_recursive_least_squares() {
    let (n, p0, r) = (4, 50.0, 3.0);
    for outputs in [1, 2] {
        let (_, data) = linear_data(n, outputs, 40, 9 + outputs as u64);
        let mut ekf = Ekf::new(n, settings(p0, 0.0, r)).unwrap();
        let mut theta = vec![0.0; n];
        // Textbook RLS (no forgetting), one scalar measurement at a time with weight 1/r:
        // K = P h / (r + hᵀ P h), theta += K (y - hᵀ theta), P -= K hᵀ P.
        let mut rls = vec![0.0; n];
        let mut p = DMatrix::<f64>::identity(n, n) * p0;
        for (h, y) in &data {
            let xi = innovation(h, y, &theta);
            ekf.update(&mut theta, h, &xi).unwrap();
            for o in 0..outputs {
                let hv = DVector::from_row_slice(&h[o * n..(o + 1) * n]);
                let ph = &p * &hv;
                let k = &ph / (r + hv.dot(&ph));
                let e = y[o] - hv.dot(&DVector::from_row_slice(&rls));
                for j in 0..n {
                    rls[j] += k[j] * e;
                }
                p -= &k * ph.transpose();
            }
            for j in 0..n {
                assert!(
                    (theta[j] - rls[j]).abs() <= 1e-10 * (1.0 + rls[j].abs()),
                    "{outputs} outputs: {theta:?} vs {rls:?}"
                );
            }
            let diff = (ekf.covariance() - &p).abs().max();
            assert!(diff <= 1e-10 * p0, "covariance differs by {diff}");
        }
    }
}

#[test]
fn ekf_with_q_zero_reaches_the_regularised_least_squares_solution() {
    let (n, outputs, p0, r) = (3, 2, 10.0, 0.5);
    let (truth, data) = linear_data(n, outputs, 60, 4);
    let theta0 = vec![0.3, -0.2, 0.1];
    let mut theta = theta0.clone();
    let mut ekf = Ekf::new(n, settings(p0, 0.0, r)).unwrap();
    for (h, y) in &data {
        let xi = innovation(h, y, &theta);
        ekf.update(&mut theta, h, &xi).unwrap();
    }
    // argmin (theta - theta0)ᵀ P0⁻¹ (theta - theta0) + Σ |y - H theta|² / r
    let mut a = DMatrix::<f64>::identity(n, n) / p0;
    let mut b = DVector::from_row_slice(&theta0) / p0;
    for (h, y) in &data {
        let hm = DMatrix::from_row_slice(outputs, n, h);
        a += hm.transpose() * &hm / r;
        b += hm.transpose() * DVector::from_row_slice(y) / r;
    }
    let exact = a.lu().solve(&b).unwrap();
    for j in 0..n {
        assert!((theta[j] - exact[j]).abs() <= 1e-9, "{theta:?} vs {exact}");
        assert!((theta[j] - truth[j]).abs() < 0.05, "far from the truth: {theta:?} vs {truth:?}");
    }
}

#[test]
fn the_decoupled_ekf_with_one_group_is_the_global_one() {
    let n = 5;
    let mut rng = Rng(17);
    let s = EkfSettings {
        p0: 100.0,
        q: Schedule::Geometric { start: 1e-2, end: 1e-6, steps: 20 },
        r: Schedule::Geometric { start: 100.0, end: 5.0, steps: 20 },
        eta: Schedule::Linear { start: 1.0, end: 0.5, steps: 30 },
        lambda: 0.999,
    };
    let mut g = Ekf::new(n, s).unwrap();
    let mut d = Dekf::new(n, vec![(0..n).collect()], s).unwrap();
    let (mut tg, mut td) = (vec![0.1; n], vec![0.1; n]);
    for step in 0..40 {
        // A nonlinear model's Jacobians change with theta: here just random each step.
        let h: Vec<f64> = (0..2 * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut xi: Vec<f64> = (0..2).map(|_| rng.range(-1.0, 1.0)).collect();
        if step % 7 == 3 {
            xi[1] = f64::NAN; // a missing target
        }
        g.update(&mut tg, &h, &xi).unwrap();
        d.update(&mut td, &h, &xi).unwrap();
        for j in 0..n {
            assert!((tg[j] - td[j]).abs() <= 1e-12 * (1.0 + tg[j].abs()), "step {step}: {tg:?} vs {td:?}");
        }
        let diff = (g.covariance() - &d.blocks()[0]).abs().max();
        assert!(diff <= 1e-10, "step {step}: covariances differ by {diff}");
    }
    assert_eq!(g.updates(), 40);
}

#[test]
fn the_decoupled_ekf_keeps_blocks_and_still_fits_a_linear_model() {
    let n = 6;
    let (truth, data) = linear_data(n, 3, 200, 21);
    let groups = vec![vec![0, 1], vec![2, 3, 4], vec![5]];
    let mut d = Dekf::new(n, groups.clone(), settings(100.0, 1e-6, 0.1)).unwrap();
    let mut g = Ekf::new(n, settings(100.0, 1e-6, 0.1)).unwrap();
    let (mut td, mut tg) = (vec![0.0; n], vec![0.0; n]);
    let mut differ = false;
    for (h, y) in &data {
        let xi = innovation(h, y, &td);
        d.update(&mut td, h, &xi).unwrap();
        let xi = innovation(h, y, &tg);
        g.update(&mut tg, h, &xi).unwrap();
        differ |= td.iter().zip(&tg).any(|(a, b)| (a - b).abs() > 1e-6);
    }
    assert!(differ, "decoupling should change the path");
    assert_eq!(d.blocks().iter().map(|b| b.nrows()).collect::<Vec<_>>(), vec![2, 3, 1]);
    for j in 0..n {
        assert!((td[j] - truth[j]).abs() < 0.02, "{td:?} vs {truth:?}");
    }
    assert!(Dekf::new(n, vec![vec![0, 1], vec![1]], settings(1.0, 0.0, 1.0)).is_err());
    assert!(Ekf::new(2, EkfSettings { lambda: 0.0, ..EkfSettings::default() }).is_err());
    assert!(g.update(&mut [0.0; 3], &[0.0; 3], &[0.0]).is_err());
}

#[test]
fn forgetting_and_annealing_enter_as_written() {
    // One value, H = 1: A = 1/(r + p), K = p A, p' = (p - K p + q) / lambda.
    let s = EkfSettings {
        p0: 4.0,
        q: Schedule::Linear { start: 0.5, end: 0.0, steps: 2 },
        r: Schedule::Geometric { start: 8.0, end: 2.0, steps: 2 },
        eta: Schedule::Constant(0.5),
        lambda: 0.8,
    };
    let mut e = Ekf::new(1, s).unwrap();
    let (mut theta, mut p, mut want) = ([0.0], 4.0, 0.0);
    for t in 0..4 {
        let (q, r) = (s.q.at(t), s.r.at(t));
        let k = p / (r + p);
        want += 0.5 * k * (1.0 - want);
        p = (p - k * p + q) / 0.8;
        let xi = [1.0 - theta[0]];
        e.update(&mut theta, &[1.0], &xi).unwrap();
        assert!((theta[0] - want).abs() < 1e-14 && (e.covariance()[(0, 0)] - p).abs() < 1e-13, "t = {t}");
    }
    assert_eq!([s.r.at(0), s.r.at(1), s.r.at(2)], [8.0, 4.0, 2.0]);
}

#[test]
fn sgd_and_l2_follow_their_formulas() {
    let mut s = Sgd::new(2, 0.1, 0.9);
    let mut x = [1.0, -1.0];
    s.step(&mut x, &[2.0, 0.0]);
    assert_eq!(x, [1.0 - 0.2, -1.0]);
    s.step(&mut x, &[2.0, 0.0]);
    // m = -0.2 + 0.9 * -0.2
    assert!((x[0] - (0.8 - 0.2 - 0.18)).abs() < 1e-15);
    let l2 = L2 { lambda: 0.01, mask: vec![true, false] };
    assert!((l2.penalty(&[3.0, 5.0]) - 0.09).abs() < 1e-15);
    let mut g = [1.0, 1.0];
    l2.add_gradient(&[3.0, 5.0], &mut g);
    assert_eq!(g, [1.06, 1.0]);
}

fn compile(src: &str) -> Circuit {
    let mut map = SourceMap::new();
    let id = map.add("x.rnn", src);
    rnnc::sema::compile(&mut map, id, None).unwrap()
}

/// Two neurons fed by one input; the truth is w = (0.8, -0.5, 0.3, 0.6, 0.2).
const FIT: &str = "circuit fit {
    param a = 0.1;
    param b = 0.1;
    param c = 0.1;
    param d = 0.1;
    param e = 0.1;
    input u;
    var x(0.1) = 0;
    output y(0.1) = 0;
    x := a * u + b * x;
    y := c * tanh(x) + d * y + e;
}";

fn fit_data(c: &Circuit, steps: usize) -> (InputRows, MeanSquared) {
    let u: Vec<f64> = (0..=steps).map(|k| (0.3 * k as f64).sin() + 0.5 * (0.11 * k as f64).cos()).collect();
    let truth = [0.8, -0.5, 0.3, 0.6, 0.2];
    let (mut x, mut y) = (0.0f64, 0.0f64);
    let mut samples = Vec::new();
    for (k, &uk) in u.iter().enumerate().take(steps + 1) {
        samples.push((k, vec![y]));
        let nx = truth[0] * uk + truth[1] * x;
        let ny = truth[2] * x.tanh() + truth[3] * y + truth[4];
        (x, y) = (nx, ny);
    }
    let _ = c;
    (InputRows::new(1, u).unwrap(), MeanSquared::new(samples))
}

fn fit_spec(c: &Circuit) -> Spec {
    Spec {
        method: Method::Euler,
        h: 0.1,
        fixed: vec![],
        wrt: (0..5).map(Wrt::Param).collect(),
        targets: vec![c.neuron("y").unwrap()],
        backend: ProgramBackend::Jit,
    }
}

#[test]
fn ekf_through_forward_sensitivities_trains_a_circuit() {
    let c = compile(FIT);
    let steps = 200;
    let (inputs, loss) = fit_data(&c, steps);
    let p = Problem::new(&c, fit_spec(&c)).unwrap();
    let mut theta = p.theta0();
    let before = Bptt::new(&p).unwrap().loss(&theta, &inputs, steps, &mut loss.clone()).unwrap();
    for (groups, name) in [(None, "global"), (Some(node_groups(&p)), "decoupled")] {
        theta = p.theta0();
        let s = settings(10.0, 1e-6, 1.0);
        let mut global = Ekf::new(5, s).unwrap();
        let mut dekf = groups.clone().map(|g| Dekf::new(5, g, s).unwrap());
        let mut r = Rtrl::new(&p).unwrap();
        for _epoch in 0..12 {
            r.start(&theta).unwrap();
            for (k, want) in loss.samples() {
                r.advance(inputs.row(*k)).unwrap();
                let xi = [want[0] - r.observed()[0]];
                let h = r.jacobian().to_vec();
                match &mut dekf {
                    Some(d) => d.update(&mut theta, &h, &xi).unwrap(),
                    None => global.update(&mut theta, &h, &xi).unwrap(),
                }
                r.set_theta(&theta).unwrap();
            }
        }
        let after = Bptt::new(&p).unwrap().loss(&theta, &inputs, steps, &mut loss.clone()).unwrap();
        assert!(after < 1e-2 * before, "{name}: loss {before} -> {after}, theta {theta:?}");
        if name == "decoupled" {
            // x's equation reads a and b, y's reads c, d and e.
            assert_eq!(groups.unwrap(), vec![vec![0, 1], vec![2, 3, 4]]);
        }
    }
}

#[test]
fn adam_through_bptt_trains_a_circuit() {
    let c = compile(FIT);
    let steps = 120;
    let (inputs, mut loss) = fit_data(&c, steps);
    let p = Problem::new(&c, fit_spec(&c)).unwrap();
    let mut theta = p.theta0();
    let mut b = Bptt::new(&p).unwrap();
    let mut adam = Adam::with(5, 0.02, 0.9, 0.999, 1e-7);
    let first = b.gradient(&theta, &inputs, steps, &mut loss).unwrap().loss;
    let mut last = first;
    for _ in 0..600 {
        let ev = b.gradient(&theta, &inputs, steps, &mut loss).unwrap();
        adam.step(&mut theta, &ev.grad);
        last = ev.loss;
    }
    assert!(last < 1e-2 * first, "loss {first} -> {last}, theta {theta:?}");
    assert_eq!(adam.updates(), 600);
}
