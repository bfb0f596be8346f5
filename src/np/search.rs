//! The searches of one order, written as resumable state machines: each [`Search::step`] asks
//! for a batch of points, gets their costs, and updates a state that serialises completely, so
//! a checkpoint after any step resumes to exactly the same result.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal, StandardUniform};
use serde::{Deserialize, Serialize};

/// Where a search stands (serialised into the checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchState {
    /// The current point (the searched params, in the order's order).
    pub x: Vec<f64>,
    /// Its cost (`None` before the first evaluation).
    pub cost: Option<f64>,
    /// Current perturbation per param.
    pub delta: Vec<f64>,
    /// Current step per param.
    pub step: Vec<f64>,
    /// Rollouts used so far at this order.
    pub trials: usize,
    /// Iterations done.
    pub iterations: usize,
    /// Nelder–Mead's simplex (points and costs), once built.
    pub simplex: Vec<(Vec<f64>, f64)>,
    /// The genetic algorithm's current generation (points and costs, best first), once built.
    #[serde(default)]
    pub population: Vec<(Vec<f64>, f64)>,
    /// Whether the order is finished.
    pub done: bool,
}

/// The search method of an order, with its fixed settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Search {
    /// NP, Nelder–Mead or the genetic algorithm.
    pub method: super::spec::SearchMethod,
    /// Perturbation sign per param (+1, -1 or 0 for both).
    pub direction: Vec<i8>,
    /// Initial deltas (for the stopping rule).
    pub delta0: Vec<f64>,
    /// Stop when every delta is below this fraction of its initial value.
    pub min_delta_ratio: f64,
    /// Rollouts allowed.
    pub budget: usize,
    /// Individuals per generation (the genetic algorithm; at least 4).
    pub population: usize,
    /// Seeds the genetic algorithm's random numbers (the spec's `seed`).
    pub seed: u64,
}

/// The genetic algorithm keeps this many of the best individuals unchanged into the next generation.
const GA_ELITES: usize = 2;
/// Individuals drawn per tournament.
const GA_TOURNAMENT: usize = 3;
/// Blend crossover (BLX-α) reaches this fraction of the parents' distance beyond either parent.
const GA_BLEND: f64 = 0.25;

/// A cost as the genetic algorithm ranks it: one that is not a number ranks last.
fn ranked(c: f64) -> f64 {
    if c.is_nan() { f64::INFINITY } else { c }
}

impl Search {
    /// The starting state at `x`.
    pub fn start(&self, x: Vec<f64>, step: Vec<f64>) -> SearchState {
        SearchState {
            x,
            cost: None,
            delta: self.delta0.clone(),
            step,
            trials: 0,
            iterations: 0,
            simplex: Vec::new(),
            population: Vec::new(),
            done: false,
        }
    }

    /// One iteration: `eval` costs a batch of points (in parallel, results in the same order).
    /// Returns whether the current point improved.
    pub fn step(&self, s: &mut SearchState, eval: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>) -> bool {
        if s.done {
            return false;
        }
        let left = self.budget.saturating_sub(s.trials);
        if left == 0 {
            s.done = true;
            return false;
        }
        let Some(cost) = s.cost else {
            let c = eval(std::slice::from_ref(&s.x));
            s.trials += 1;
            s.cost = c.first().copied();
            return false;
        };
        let improved = match self.method {
            super::spec::SearchMethod::Np => self.np_step(s, cost, left, eval),
            super::spec::SearchMethod::NelderMead => self.nm_step(s, left, eval),
            super::spec::SearchMethod::Ga => self.ga_step(s, cost, left, eval),
        };
        s.iterations += 1;
        if s.trials >= self.budget || s.delta.iter().zip(&self.delta0).all(|(d, d0)| *d < self.min_delta_ratio * d0) {
            s.done = true;
        }
        improved
    }

    /// Numerical perturbation: probe every coefficient by ±delta, estimate the slope, move down
    /// it by `step`, keep the best point seen; halve delta and step when nothing improved.
    fn np_step(
        &self,
        s: &mut SearchState,
        cost: f64,
        left: usize,
        eval: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>,
    ) -> bool {
        let n = s.x.len();
        let mut points = Vec::new();
        let mut which = Vec::new(); // (param, sign)
        for i in 0..n {
            for sign in [1.0, -1.0] {
                let d = self.direction.get(i).copied().unwrap_or(0);
                if d != 0 && (d as f64) != sign {
                    continue;
                }
                let mut p = s.x.clone();
                p[i] += sign * s.delta[i];
                points.push(p);
                which.push((i, sign));
            }
        }
        // The move needs one more rollout; a budget too small for the probes ends the order.
        if points.len() + 1 > left {
            s.done = true;
            return false;
        }
        let costs = eval(&points);
        s.trials += points.len();
        // Cost change per delta, so that params of different scales compare.
        let slope: Vec<f64> = (0..n)
            .map(|i| {
                let plus = which.iter().position(|&(j, sg)| j == i && sg > 0.0).map(|k| costs[k]);
                let minus = which.iter().position(|&(j, sg)| j == i && sg < 0.0).map(|k| costs[k]);
                match (plus, minus) {
                    (Some(p), Some(m)) => (p - m) / 2.0,
                    (Some(p), None) => p - cost,
                    (None, Some(m)) => cost - m,
                    (None, None) => 0.0,
                }
            })
            .collect();
        let biggest = slope.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut best = (cost, None::<Vec<f64>>);
        for (p, c) in points.iter().zip(&costs) {
            if *c < best.0 {
                best = (*c, Some(p.clone()));
            }
        }
        if biggest > 0.0 && biggest.is_finite() {
            let moved: Vec<f64> = (0..n).map(|i| s.x[i] - s.step[i] * slope[i] / biggest).collect();
            let c = eval(std::slice::from_ref(&moved));
            s.trials += 1;
            if let Some(&c) = c.first()
                && c < best.0
            {
                best = (c, Some(moved));
            }
        }
        match best {
            (c, Some(p)) => {
                s.x = p;
                s.cost = Some(c);
                true
            }
            (_, None) => {
                for d in &mut s.delta {
                    *d *= 0.5;
                }
                for st in &mut s.step {
                    *st *= 0.5;
                }
                false
            }
        }
    }

    /// Nelder–Mead on the same budget: reflection, expansion, contraction, shrink.
    fn nm_step(&self, s: &mut SearchState, left: usize, eval: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>) -> bool {
        let n = s.x.len();
        let before = s.cost.unwrap_or(f64::INFINITY);
        if s.simplex.is_empty() {
            let points: Vec<Vec<f64>> = (0..n)
                .map(|i| {
                    let mut p = s.x.clone();
                    p[i] += s.step[i];
                    p
                })
                .collect();
            if points.len() > left {
                s.done = true;
                return false;
            }
            let costs = eval(&points);
            s.trials += n;
            s.simplex.push((s.x.clone(), before));
            s.simplex.extend(points.into_iter().zip(costs));
        } else {
            s.simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
            let worst = s.simplex[n].clone();
            let centroid: Vec<f64> =
                (0..n).map(|i| s.simplex[..n].iter().map(|p| p.0[i]).sum::<f64>() / n as f64).collect();
            let along = |t: f64| -> Vec<f64> { (0..n).map(|i| centroid[i] + t * (worst.0[i] - centroid[i])).collect() };
            let r = along(-1.0);
            let cr = eval(std::slice::from_ref(&r))[0];
            s.trials += 1;
            let (best_c, second_c) = (s.simplex[0].1, s.simplex[n - 1].1);
            if cr < best_c && s.trials < self.budget {
                let e = along(-2.0);
                let ce = eval(std::slice::from_ref(&e))[0];
                s.trials += 1;
                s.simplex[n] = if ce < cr { (e, ce) } else { (r, cr) };
            } else if cr < second_c {
                s.simplex[n] = (r, cr);
            } else if s.trials < self.budget {
                let c = if cr < worst.1 { along(-0.5) } else { along(0.5) };
                let cc = eval(std::slice::from_ref(&c))[0];
                s.trials += 1;
                if cc < worst.1.min(cr) {
                    s.simplex[n] = (c, cc);
                } else if s.trials + n <= self.budget {
                    // Shrink towards the best point.
                    let best = s.simplex[0].0.clone();
                    let points: Vec<Vec<f64>> = s.simplex[1..]
                        .iter()
                        .map(|(p, _)| (0..n).map(|i| best[i] + 0.5 * (p[i] - best[i])).collect())
                        .collect();
                    let costs = eval(&points);
                    s.trials += n;
                    for (k, (p, c)) in points.into_iter().zip(costs).enumerate() {
                        s.simplex[k + 1] = (p, c);
                    }
                    for d in &mut s.delta {
                        *d *= 0.5;
                    }
                }
            }
        }
        s.simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (p, c) = s.simplex[0].clone();
        if c < before {
            s.x = p;
            s.cost = Some(c);
            true
        } else {
            false
        }
    }

    /// The genetic algorithm's random numbers for one generation: a pure function of the seed and
    /// the generation, so a resumed search draws the same numbers without storing the generator.
    fn ga_rng(&self, generation: usize) -> ChaCha8Rng {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&self.seed.to_le_bytes());
        key[8..16].copy_from_slice(&(generation as u64).to_le_bytes());
        key[16..18].copy_from_slice(b"ga");
        ChaCha8Rng::from_seed(key)
    }

    /// One generation of a real-coded genetic algorithm over all the params at once (CPG/GA,
    /// seed 003 §6.1). Generation 0 is the current point plus `population − 1` individuals drawn
    /// around it (Gaussian, spread `delta`); each later one keeps the best [`GA_ELITES`] and
    /// breeds the rest by tournament selection, blend crossover and Gaussian mutation (sigma
    /// `step`, each param with probability 1/n). Offspring are costed as one batch; the last
    /// generation is cut to the budget. Hand-written rather than taken from a GA crate: it must
    /// be a resumable state machine whose whole state (the population) serialises.
    fn ga_step(
        &self,
        s: &mut SearchState,
        cost: f64,
        left: usize,
        eval: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>,
    ) -> bool {
        let n = s.x.len();
        let size = self.population.max(4);
        let mut rng = self.ga_rng(s.iterations);
        let gauss = |rng: &mut ChaCha8Rng| -> f64 { StandardNormal.sample(rng) };
        let children: Vec<Vec<f64>> = if s.population.is_empty() {
            s.population.push((s.x.clone(), ranked(cost)));
            (1..size.min(left + 1)).map(|_| (0..n).map(|i| s.x[i] + s.delta[i] * gauss(&mut rng)).collect()).collect()
        } else {
            let len = s.population.len() as u64;
            let elites = GA_ELITES.min(s.population.len());
            let pick = |rng: &mut ChaCha8Rng| -> usize {
                // The population is sorted best first: the smallest index drawn wins.
                (0..GA_TOURNAMENT).map(|_| (rng.next_u64() % len) as usize).min().unwrap_or(0)
            };
            let children = (0..(size - elites).min(left))
                .map(|_| {
                    let (ia, ib) = (pick(&mut rng), pick(&mut rng));
                    let (a, b) = (&s.population[ia].0, &s.population[ib].0);
                    let mut mutated = false;
                    let mut child: Vec<f64> = (0..n)
                        .map(|i| {
                            let u: f64 = StandardUniform.sample(&mut rng);
                            let mut v = a[i] + (u * (1.0 + 2.0 * GA_BLEND) - GA_BLEND) * (b[i] - a[i]);
                            let m: f64 = StandardUniform.sample(&mut rng);
                            if m * (n as f64) < 1.0 {
                                v += s.step[i] * gauss(&mut rng);
                                mutated = true;
                            }
                            v
                        })
                        .collect();
                    // A parent crossed with itself and left unmutated would cost a rollout for
                    // a point already known: mutate one param.
                    if ia == ib && !mutated && n > 0 {
                        let i = (rng.next_u64() % n as u64) as usize;
                        child[i] += s.step[i] * gauss(&mut rng);
                    }
                    child
                })
                .collect();
            s.population.truncate(elites);
            children
        };
        let costs = eval(&children);
        s.trials += children.len();
        let before = ranked(s.cost.unwrap_or(f64::INFINITY));
        s.population.extend(children.into_iter().zip(costs).map(|(p, c)| (p, ranked(c))));
        s.population.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (p, c) = &s.population[0];
        if *c < before {
            s.x = p.clone();
            s.cost = Some(*c);
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::np::spec::SearchMethod;

    fn bowl(p: &[f64]) -> f64 {
        (p[0] - 1.0).powi(2) + 4.0 * (p[1] + 0.5).powi(2)
    }

    fn search(method: SearchMethod, budget: usize, seed: u64) -> Search {
        Search {
            method,
            direction: vec![0, 0],
            delta0: vec![0.1, 0.1],
            min_delta_ratio: 1e-4,
            budget,
            population: 12,
            seed,
        }
    }

    fn run_search(search: &Search) -> SearchState {
        let mut s = search.start(vec![0.0, 0.0], vec![0.3, 0.3]);
        let mut eval = |ps: &[Vec<f64>]| ps.iter().map(|p| bowl(p)).collect::<Vec<_>>();
        while !s.done {
            search.step(&mut s, &mut eval);
        }
        s
    }

    fn run(method: SearchMethod, budget: usize) -> SearchState {
        run_search(&search(method, budget, 1))
    }

    #[test]
    fn every_method_finds_the_bottom_of_a_bowl_within_budget() {
        for method in [SearchMethod::Np, SearchMethod::NelderMead, SearchMethod::Ga] {
            let s = run(method, 400);
            assert!(s.trials <= 400, "{method:?} used {}", s.trials);
            let c = s.cost.expect("evaluated");
            // The GA's mutations keep their size, so it ends coarser than the others (from a
            // start costing 2: over 30 seeds its worst was 3e-4).
            let tolerance = if method == SearchMethod::Ga { 1e-2 } else { 1e-3 };
            assert!(c < tolerance, "{method:?}: cost {c} at {:?}", s.x);
            assert!((c - bowl(&s.x)).abs() < 1e-12, "the cost is the point's");
        }
    }

    #[test]
    fn a_search_resumed_from_any_serialised_state_ends_where_an_uninterrupted_one_does() {
        for method in [SearchMethod::Np, SearchMethod::NelderMead, SearchMethod::Ga] {
            let whole = run(method, 200);
            let search = search(method, 200, 1);
            let mut eval = |ps: &[Vec<f64>]| ps.iter().map(|p| bowl(p)).collect::<Vec<_>>();
            let mut s = search.start(vec![0.0, 0.0], vec![0.3, 0.3]);
            let mut k = 0;
            while !s.done {
                search.step(&mut s, &mut eval);
                k += 1;
                if k % 3 == 0 {
                    let text = serde_json::to_string(&s).expect("serialises");
                    s = serde_json::from_str(&text).expect("reads back");
                }
            }
            assert_eq!(s, whole, "{method:?}");
        }
    }

    #[test]
    fn the_genetic_algorithm_repeats_for_a_seed_and_differs_for_another() {
        let a = run_search(&search(SearchMethod::Ga, 100, 7));
        assert_eq!(a, run_search(&search(SearchMethod::Ga, 100, 7)));
        assert_ne!(a.population, run_search(&search(SearchMethod::Ga, 100, 8)).population);
        // Every seed gets there on its whole budget, the current point the best individual seen.
        for seed in 0..8 {
            let s = run_search(&search(SearchMethod::Ga, 400, seed));
            let c = s.cost.expect("evaluated");
            assert_eq!(s.trials, 400, "seed {seed}: the GA spends its budget");
            assert!(c < 1e-2, "seed {seed}: cost {c} at {:?}", s.x);
            assert!(s.population.iter().all(|(_, pc)| *pc >= c), "seed {seed}");
        }
    }

    #[test]
    fn the_genetic_algorithm_never_exceeds_its_budget() {
        for budget in [1, 2, 5, 12, 13, 25, 37, 100] {
            let search = search(SearchMethod::Ga, budget, 3);
            let mut s = search.start(vec![0.0, 0.0], vec![0.3, 0.3]);
            let mut used = 0;
            let mut eval = |ps: &[Vec<f64>]| {
                used += ps.len();
                ps.iter().map(|p| bowl(p)).collect::<Vec<_>>()
            };
            while !s.done {
                search.step(&mut s, &mut eval);
            }
            assert_eq!((s.trials, used), (budget, budget), "budget {budget}");
        }
    }

    #[test]
    fn a_checkpoint_without_a_population_still_reads() {
        let s = search(SearchMethod::Np, 10, 0).start(vec![0.0], vec![0.1]);
        let mut v = serde_json::to_value(&s).expect("serialises");
        v.as_object_mut().expect("an object").remove("population");
        let back: SearchState = serde_json::from_value(v).expect("reads without `population`");
        assert_eq!(back, s);
    }

    #[test]
    fn one_sided_np_probes_only_the_given_direction() {
        let search = Search {
            method: SearchMethod::Np,
            direction: vec![1, -1],
            delta0: vec![0.1, 0.1],
            min_delta_ratio: 1e-3,
            budget: 50,
            population: 12,
            seed: 0,
        };
        let mut s = search.start(vec![0.0, 0.0], vec![0.2, 0.2]);
        let mut seen = Vec::new();
        let mut eval = |ps: &[Vec<f64>]| {
            seen.extend(ps.iter().cloned());
            ps.iter().map(|p| bowl(p)).collect::<Vec<_>>()
        };
        search.step(&mut s, &mut eval);
        search.step(&mut s, &mut eval);
        assert_eq!(seen[1], vec![0.1, 0.0]);
        assert_eq!(seen[2], vec![0.0, -0.1]);
        assert_eq!(s.trials, 4, "base, two probes, one move");
    }
}

#[cfg(test)]
mod space {
    #[test]
    fn ordering_shrinks_the_search_space_as_the_seed_computes() {
        // n = 16 candidate values, m = 50 coefficients, j = 5 orders: 16^50 = 2^200 ≈ 1.6e60
        // at once, against 5·16^10 = 5·2^40 ≈ 5.5e12 order by order. (The seed's printed
        // figures differ; these are the arithmetic.)
        let (joint, ordered) = crate::np::search_space(16.0, 50.0, 5.0);
        assert!((joint / 2f64.powi(200) - 1.0).abs() < 1e-12 && (joint / 1.6e60 - 1.0).abs() < 0.01, "{joint:e}");
        assert!(
            (ordered / (5.0 * 2f64.powi(40)) - 1.0).abs() < 1e-12 && (ordered / 5.5e12 - 1.0).abs() < 0.01,
            "{ordered:e}"
        );
    }
}
