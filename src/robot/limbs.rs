//! What the pictures of a run group by: the feet with their sole outlines, and the joints by limb
//! (a leg is the chain from the root to a foot; the other joints are grouped by the branch of the
//! tree they hang from).

use super::metrics::convex_hull;
use super::model::RobotModel;
use super::record::{FootGeom, Limb};

/// The feet, in [`RobotModel::feet`] order, each with its sole outline in its link's frame.
pub fn feet(model: &RobotModel) -> Vec<FootGeom> {
    model
        .feet()
        .into_iter()
        .map(|name| {
            let pads: Vec<_> = model.pads.iter().filter(|p| p.foot == name).collect();
            let link = pads.first().map_or(model.root, |p| p.link);
            let corners: Vec<[f64; 2]> = pads
                .iter()
                .filter(|p| p.link == link)
                .flat_map(|p| {
                    let (hx, hy) = (p.size[0] / 2.0, p.size[1] / 2.0);
                    [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)].map(|(dx, dy)| [p.xyz[0] + dx, p.xyz[1] + dy])
                })
                .collect();
            FootGeom { name, link, sole: convex_hull(&corners) }
        })
        .collect()
}

/// "left", "right" or nothing, from a name's first word (`l`, `l_knee`, `left_arm`, `L_HIP`).
fn side(name: &str) -> Option<&'static str> {
    let first = name.split(['_', '-', '.', ' ']).next().unwrap_or("").to_ascii_lowercase();
    match first.as_str() {
        "l" | "left" => Some("left"),
        "r" | "right" => Some("right"),
        _ => None,
    }
}

/// The joints (motor indices, as [`RobotModel::motors`] numbers them) by limb: one limb per foot
/// (the joints between the root and that foot's link), then the remaining joints by the branch
/// of the tree they hang from, branches of one side merged ("left arm"), the rest as "other
/// joints". Limbs keep the motors' order; empty ones are left out.
pub fn limbs(model: &RobotModel) -> Vec<Limb> {
    let motors: Vec<usize> = model.motors().map(|(j, _)| j).collect();
    let motor_of = |joint: usize| motors.iter().position(|&j| j == joint);
    // The joint whose child is each link: the tree's parent edges.
    let parent_joint = |link: usize| model.joints.iter().position(|j| j.child == link);
    let path = |mut link: usize| {
        let mut out = Vec::new();
        // A tree has no cycles, but a bound keeps a broken model from looping.
        for _ in 0..=model.joints.len() {
            let Some(j) = parent_joint(link) else { break };
            out.push(j);
            link = model.joints[j].parent;
        }
        out
    };
    let mut taken = vec![false; motors.len()];
    let mut limbs: Vec<Limb> = Vec::new();
    let push = |limbs: &mut Vec<Limb>, name: String, joints: Vec<usize>| {
        if joints.is_empty() {
            return;
        }
        match limbs.iter_mut().find(|l| l.name == name) {
            Some(l) => {
                l.joints.extend(joints);
                l.joints.sort_unstable();
            }
            None => limbs.push(Limb { name, joints }),
        }
    };
    for foot in feet(model) {
        let mut joints: Vec<usize> = path(foot.link).into_iter().filter_map(motor_of).collect();
        joints.retain(|&m| !taken[m]);
        joints.sort_unstable();
        for &m in &joints {
            taken[m] = true;
        }
        let name = match side(&foot.name) {
            Some(s) => format!("{s} leg"),
            None => format!("leg `{}`", foot.name),
        };
        push(&mut limbs, name, joints);
    }
    // The rest by branch: the first joint below the root on each joint's path.
    let mut branches: Vec<(usize, Vec<usize>)> = Vec::new();
    for (m, &j) in motors.iter().enumerate() {
        if taken[m] {
            continue;
        }
        let top = path(model.joints[j].child).last().copied().unwrap_or(j);
        match branches.iter_mut().find(|(t, _)| *t == top) {
            Some((_, v)) => v.push(m),
            None => branches.push((top, vec![m])),
        }
    }
    for (_, joints) in branches {
        let names: Vec<&str> = joints.iter().map(|&m| model.joints[motors[m]].name.as_str()).collect();
        let s = side(names[0]).filter(|s| names.iter().all(|n| side(n) == Some(*s)));
        let name = match s {
            Some(s) => format!("{s} arm"),
            None => "other joints".to_string(),
        };
        push(&mut limbs, name, joints);
    }
    limbs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::urdf;

    fn model(name: &str) -> RobotModel {
        let mut map = crate::source::SourceMap::default();
        let (n, text) = urdf::builtin(name).expect("a built-in robot");
        let file = map.add(n, text);
        urdf::parse(&map, file).expect("the built-in parses")
    }

    #[test]
    fn the_builtins_split_into_legs_and_arms() {
        let m = model("hoap1");
        let hoap = limbs(&m);
        let names: Vec<&str> = hoap.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["left leg", "right leg", "left arm", "right arm"]);
        let joint = |k: usize| m.motors().nth(k).map(|(_, j)| j.name.clone()).unwrap_or_default();
        assert_eq!(hoap[0].joints.len(), 6);
        assert!(hoap[0].joints.iter().all(|&k| joint(k).starts_with("l_")), "{hoap:?}");
        assert!(hoap[3].joints.iter().all(|&k| joint(k).starts_with("r_")), "{hoap:?}");
        let mut all: Vec<usize> = hoap.iter().flat_map(|l| l.joints.clone()).collect();
        all.sort_unstable();
        assert_eq!(all, (0..20).collect::<Vec<_>>(), "every joint in exactly one limb");
        let names: Vec<String> = limbs(&model("biped12")).into_iter().map(|l| l.name).collect();
        assert_eq!(names, ["left leg", "right leg"]);
        assert_eq!(limbs(&model("bioloid")).len(), 4);
    }

    #[test]
    fn a_sole_is_the_hull_of_its_pads() {
        let f = feet(&model("hoap1"));
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].sole.len(), 4, "{:?}", f[0].sole);
        // HOAP-1's sole is 0.094 x 0.062 m and its pads sit at the corners.
        let span = |k: usize| {
            let v = f[0].sole.iter().map(|p| p[k]);
            v.clone().fold(f64::NEG_INFINITY, f64::max) - v.fold(f64::INFINITY, f64::min)
        };
        assert!((span(0) - 0.094).abs() < 0.003 && (span(1) - 0.062).abs() < 0.003, "{:?}", f[0].sole);
    }
}
