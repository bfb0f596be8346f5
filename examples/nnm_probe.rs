//! Scratch: does the preset walk work with a proportional weight shift? (not committed)
use rnnc::exec::{Backend, Inputs, Interp};
use rnnc::ir::{Bound, Circuit};
use rnnc::robot::ports::Ports;
use rnnc::robot::rollout::{Evaluator, Rollout};
use rnnc::robot::run::{LoopOptions, TickHook, TickView};
use rnnc::robot::urdf;
use rnnc::robot::world::PhysicsOptions;
use rnnc::solve::{Method, Stepper};
use rnnc::source::SourceMap;
use std::cell::RefCell;
use std::rc::Rc;

struct Cmd(Rc<RefCell<[f64; 3]>>);
impl Inputs for Cmd {
    fn at(&mut self, _t: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.0.borrow()[..]);
    }
}

struct Probe<'c> {
    pre: Interp<'c>,
    circuit: &'c Circuit,
    cmd: Rc<RefCell<[f64; 3]>>,
    y: Vec<f64>,
    vals: Vec<f64>,
    st: Stepper,
    outs: Vec<(usize, usize)>,
    s: Sens,
    m: Mot,
    phase: usize,
    t0: f64,
    w: f64,
    ext: [f64; 2],
    steps: u32,
    kp: f64,
    log: bool,
    lift: f64,
    upn: [usize; 2],
    first: bool,
}
struct Sens {
    lf: usize,
    rf: usize,
    lc: usize,
    rc: usize,
    roll: usize,
    pitch: usize,
}
struct Mot {
    hr: [usize; 2],
    ar: [usize; 2],
    hp: [usize; 2],
    kn: [usize; 2],
    ap: [usize; 2],
}

impl TickHook for Probe<'_> {
    fn tick(&mut self, v: &TickView<'_>, goals: &mut [f64]) -> bool {
        let r = v.readings;
        let (fl, fr) = (r[self.s.lf], r[self.s.rf]);
        let ds = if fl + fr > 0.5 {
            (fl * (3.85 + 100.0 * r[self.s.lc]) + fr * (-3.85 + 100.0 * r[self.s.rc])) / (fl + fr)
        } else {
            0.0
        };
        let lcop = 100.0 * r[self.s.lc];
        let rcop = 100.0 * r[self.s.rc];
        let t = v.t;
        let el = t - self.t0;
        // phases: 0 shift L, 1 lift R, 2 hold, 3 tilt, 4 put down R, 5 shift R, 6 lift L, 7 hold, 8 tilt, 9 put down L
        let (target, meas): ((f64, f64), f64) = match self.phase {
            0 => ((1.0, 2.0), ds),
            1 => ((0.0, 1.0), lcop),
            2 | 3 => ((-1.0, 0.0), lcop),
            4 => ((-1.0, 1.0), lcop),
            5 => ((-2.0, -1.0), ds),
            6 => ((-1.0, 0.0), rcop),
            7 | 8 => ((0.0, 1.0), rcop),
            _ => ((-1.0, 1.0), rcop),
        };
        let mid = 0.5 * (target.0 + target.1);
        let err = if meas < target.0 || meas > target.1 { mid - meas } else { 0.0 };
        self.w += self.kp * err * 0.005;
        let mut cmd = *self.cmd.borrow();
        let lifted = |s: &Self, k: usize| s.lift * s.vals[s.upn[k]];
        let next = match self.phase {
            0 | 5 => el > 0.3 && err == 0.0 || el > 3.0,
            1 | 6 | 3 | 8 => el > 0.5,
            2 | 7 => el > 0.2 && err == 0.0 || el > 2.0,
            4 | 9 => {
                let k = if self.phase == 4 { 1 } else { 0 };
                self.ext[k] = (self.ext[k] + 0.6 * 0.005).min(self.lift);
                self.ext[k] >= self.lift - 1e-9
            }
            _ => false,
        };
        if next {
            if self.phase == 4 || self.phase == 9 {
                self.steps += 1;
            }
            self.phase = (self.phase + 1) % 10;
            self.t0 = t;
            if self.log {
                eprintln!(
                    "t={t:.2} -> phase {} w={:.3} ds={ds:.2} l={lcop:.2} r={rcop:.2} fl={fl:.1} fr={fr:.1} steps={} roll={:.1}",
                    self.phase,
                    self.w,
                    self.steps,
                    r[self.s.roll].to_degrees()
                );
            }
            match self.phase {
                1 => cmd[0] = 1.0,
                3 => cmd[2] = 1.0,
                4 => cmd[0] = 0.0,
                6 => cmd[1] = 1.0,
                8 => cmd[2] = -1.0,
                9 => cmd[1] = 0.0,
                _ => {}
            }
            *self.cmd.borrow_mut() = cmd;
        }
        let _ = self.first;
        // preset
        self.pre.observe(t, &self.y, &mut self.vals);
        for &(n, k) in &self.outs {
            goals[k] = self.vals[n];
        }
        for k in 0..2 {
            goals[self.m.hr[k]] = -self.w;
            goals[self.m.ar[k]] = self.w;
            let e = self.ext[k].min(lifted(self, k));
            goals[self.m.hp[k]] += e;
            goals[self.m.kn[k]] -= 2.0 * e;
            goals[self.m.ap[k]] += e;
            if lifted(self, k) < 1e-3 && cmd[k] == 0.0 {
                self.ext[k] = 0.0;
            }
        }
        let _ = self.pre.len();
        self.st.advance(&mut self.pre, &mut self.y, t, t + 0.005, 0.001).ok();
        let _ = self.circuit;
        let fallen = v.fallen || r[self.s.roll].abs() > 0.5 || r[self.s.pitch].abs() > 0.5;
        if fallen && self.log {
            eprintln!("FELL t={t:.2} phase {} steps {}", self.phase, self.steps);
        }
        !fallen && self.steps < 20
    }
}

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let kp = args.first().copied().unwrap_or(0.5);
    let lift = args.get(1).copied().unwrap_or(0.3);
    let stride = args.get(2).copied().unwrap_or(0.1);
    let (f, text) = urdf::builtin("bioloid").unwrap();
    let mut map = SourceMap::new();
    let id = map.add(f, text);
    let model = urdf::parse(&map, id).unwrap();
    let src = std::fs::read_to_string("circuits/bioloid/walk.rnn").unwrap();
    let fid = map.add("walk.rnn", src);
    let crouch = rnnc::sema::compile(&mut map, fid, Some("crouch")).unwrap();
    let preset = rnnc::sema::compile(&mut map, fid, Some("preset")).unwrap();
    let cb: Bound = crouch.bind(&[]).unwrap();
    use rnnc::ir::Override;
    let pb = preset
        .bind(&[
            Override::Param(preset.param("lift").unwrap(), lift),
            Override::Param(preset.param("stride").unwrap(), stride),
        ])
        .unwrap();
    let ports = Ports::of(&model);
    let sp = |n: &str| ports.sensors.iter().position(|p| p.name == n).unwrap();
    let mp = |n: &str| ports.motors.iter().position(|p| p.name == n).unwrap();
    let cmd = Rc::new(RefCell::new([0.0; 3]));
    let pre = Interp::new(&preset, &pb, Box::new(Cmd(cmd.clone())));
    let y = pre.initial_state();
    let n = pre.n_neurons();
    let outs = preset.outputs().into_iter().map(|o| (o, mp(&preset.neurons[o].name))).collect();
    let up_r = preset.neurons.iter().position(|x| x.name == "up_r").unwrap();
    let up_l = preset.neurons.iter().position(|x| x.name == "up_l").unwrap();
    let mut probe = Probe {
        st: Stepper::new(Method::Rk4, y.len()),
        pre,
        circuit: &preset,
        cmd,
        y,
        vals: vec![0.0; n],
        outs,
        s: Sens {
            lf: sp("l_force"),
            rf: sp("r_force"),
            lc: sp("l_cop_y"),
            rc: sp("r_cop_y"),
            roll: sp("torso_roll"),
            pitch: sp("torso_pitch"),
        },
        m: Mot {
            hr: [mp("r_hip_roll"), mp("l_hip_roll")],
            ar: [mp("r_ankle_roll"), mp("l_ankle_roll")],
            hp: [mp("r_hip_pitch"), mp("l_hip_pitch")],
            kn: [mp("r_knee"), mp("l_knee")],
            ap: [mp("r_ankle_pitch"), mp("l_ankle_pitch")],
        },
        phase: 0,
        t0: 0.0,
        w: 0.0,
        ext: [0.0; 2],
        steps: 0,
        kp,
        log: true,
        lift,
        upn: [up_r, up_l],
        first: true,
    };
    let physics = PhysicsOptions { solver_iterations: 8, ..PhysicsOptions::default() };
    let opts = LoopOptions {
        duration: 100.0,
        control_dt: 0.005,
        circuit_dt: 0.005,
        method: Method::Rk4,
        noise: 0.0,
        seed: 0,
        stop_after_fall: None,
        record: true,
    };
    let ro = Rollout::new(&crouch, model).unwrap();
    let start = std::time::Instant::now();
    let out = ro.run_with(&cb, physics, &opts, Evaluator::Interp, Some(&mut probe)).unwrap();
    eprintln!(
        "steps {} dist {:.3} t {:.2} wall {:.2}s fell {}",
        probe.steps,
        out.metrics.distance_m,
        out.recording.frames.last().unwrap().t,
        start.elapsed().as_secs_f64(),
        out.metrics.fell
    );
    let html = rnnc::robot::replay::to_html_at(&out.recording, "probe", 30.0);
    std::fs::write("/tmp/probe.html", html).unwrap();
}
