//! The link/joint tree: joint ends resolved to links, and the checks that the links form one tree
//! (no link with two parents, no cycle, one root).

use super::code;
use super::raw::{RawJoint, RawLink};
use super::report::{Report, list, short};
use crate::diag::Diag;
use crate::source::Span;
use std::collections::{HashMap, VecDeque};

/// The names of a file's links and joints, and the links every joint connects.
pub(super) struct Names<'a> {
    /// Each link name's first link.
    pub(super) link_index: HashMap<&'a str, usize>,
    /// Each joint name's first joint.
    pub(super) joint_index: HashMap<&'a str, usize>,
    /// Parent and child link of every joint; `None` where an end is missing or unknown.
    pub(super) ends: Vec<Option<(usize, usize)>>,
    /// Two links share a name (reported).
    pub(super) duplicate_links: bool,
}

/// Indexes the names, reporting duplicates, and resolves every joint's ends, reporting unknown links.
pub(super) fn resolve<'a>(report: &mut Report, links: &[RawLink<'a>], joints: &[RawJoint<'a>]) -> Names<'a> {
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    let mut duplicate_links = false;
    for (i, l) in links.iter().enumerate() {
        match link_index.get(l.name).and_then(|&f| links.get(f)) {
            Some(first) => {
                duplicate_links = true;
                report.duplicate("link", l.name, l.name_span, first.name_span);
            }
            None => {
                link_index.insert(l.name, i);
            }
        }
    }
    let link_names: Vec<&str> = links.iter().map(|l| l.name).collect();
    let mut joint_index: HashMap<&str, usize> = HashMap::new();
    for (i, j) in joints.iter().enumerate() {
        if j.name.is_empty() {
            continue; // a missing name was reported already
        }
        match joint_index.get(j.name).and_then(|&f| joints.get(f)) {
            Some(first) => report.duplicate("joint", j.name, j.name_span, first.name_span),
            None => {
                joint_index.insert(j.name, i);
            }
        }
    }
    let mut ends: Vec<Option<(usize, usize)>> = Vec::with_capacity(joints.len());
    for j in joints {
        let mut end = |end: Option<(&str, Span)>| -> Option<usize> {
            let (n, span) = end?;
            let found = link_index.get(n).copied();
            if found.is_none() {
                report.unknown("link", n, span, &link_names);
            }
            found
        };
        let p = end(j.parent);
        let c = end(j.child);
        ends.push(p.zip(c));
    }
    Names { link_index, joint_index, ends, duplicate_links }
}

/// Reports links with two parents, self-attached links, several roots and cycles. Returns
/// whether the links form one tree. Every joint end must be resolved.
pub(super) fn check(
    report: &mut Report,
    links: &[RawLink],
    joints: &[RawJoint],
    ends: &[Option<(usize, usize)>],
) -> bool {
    let before = report.count();
    let parents = parent_joints(links.len(), ends);
    for (ji, (j, e)) in joints.iter().zip(ends).enumerate() {
        let Some((p, c)) = *e else { continue };
        let child_name = links.get(c).map_or("", |l| l.name);
        if p == c {
            report.error(
                code::TREE,
                j.tag,
                format!("joint `{}` attaches link `{}` to itself", short(j.name), short(child_name)),
                "parent and child are the same link",
                "a joint connects two different links".to_string(),
            );
            continue;
        }
        // `parents` keeps the first joint naming each child; any later one is a second parent.
        if let Some(first) = parents.get(c).copied().flatten()
            && first != ji
        {
            let second_span = j.child.map_or(j.tag, |(_, s)| s);
            let first_span = joints.get(first).and_then(|f| f.child).map_or(j.tag, |(_, s)| s);
            let d = Diag::error(code::TREE, format!("link `{}` has two parents", short(child_name)))
                .label(second_span, format!("joint `{}` makes it a child again", short(j.name)))
                .label(first_span, "first made a child here")
                .help("a link hangs from one joint: remove one of the joints, or attach it to another link");
            report.push(d);
        }
    }
    if report.count() > before {
        return false;
    }
    let roots: Vec<usize> = (0..links.len()).filter(|&l| parents.get(l).copied().flatten().is_none()).collect();
    if roots.len() > 1 {
        let names: Vec<&str> = roots.iter().filter_map(|&l| links.get(l)).map(|l| l.name).collect();
        let mut d = Diag::error(code::TREE, format!("{} links have no parent joint: {}", roots.len(), list(&names, 6)))
            .help("a robot is one tree with one root link: connect the others to it with joints (a fixed joint welds)");
        for (k, l) in roots.iter().filter_map(|&l| links.get(l)).take(6).enumerate() {
            d = d.label(l.tag, if k == 0 { "a root" } else { "another root" });
        }
        report.push(d);
        return false;
    }
    // With one parent per link, links the root does not reach lie on a cycle or hang below
    // one: walk up from each until a link repeats.
    let reach = reachable(roots.first().copied(), links.len(), ends);
    let mut done = vec![false; links.len()];
    for start in 0..links.len() {
        if reach.get(start).copied().unwrap_or(true) || done.get(start).copied().unwrap_or(true) {
            continue;
        }
        let mut seen_at: HashMap<usize, usize> = HashMap::new();
        let mut path: Vec<usize> = Vec::new(); // joints walked, child to parent
        let mut l = start;
        // Each step visits a new link, so this ends within `links.len()` steps.
        loop {
            if done.get(l).copied().unwrap_or(true) {
                break; // joined a walk that has been reported already
            }
            if let Some(&at) = seen_at.get(&l) {
                let cycle = path.get(at..).unwrap_or(&[]);
                let names: Vec<&str> = cycle.iter().filter_map(|&j| joints.get(j)).map(|j| j.name).collect();
                let mut d = Diag::error(code::TREE, format!("the joints {} form a cycle", list(&names, 6)))
                    .help("URDF links form a tree: remove one joint of the cycle");
                for j in cycle.iter().filter_map(|&j| joints.get(j)).take(6) {
                    d = d.label(j.tag, "on the cycle");
                }
                report.push(d);
                break;
            }
            seen_at.insert(l, path.len());
            let Some(j) = parents.get(l).copied().flatten() else { break };
            let Some((p, _)) = ends.get(j).copied().flatten() else { break };
            path.push(j);
            l = p;
        }
        for &k in seen_at.keys() {
            if let Some(d) = done.get_mut(k) {
                *d = true;
            }
        }
    }
    report.count() == before
}

/// For each link, the first joint (in file order) that has it as its child.
pub(super) fn parent_joints(n: usize, ends: &[Option<(usize, usize)>]) -> Vec<Option<usize>> {
    let mut parents = vec![None; n];
    for (ji, e) in ends.iter().enumerate() {
        if let Some((p, c)) = *e
            && p != c
            && let Some(slot) = parents.get_mut(c)
            && slot.is_none()
        {
            *slot = Some(ji);
        }
    }
    parents
}

/// Which links can be reached from `root` along joints (iteratively, breadth-first).
fn reachable(root: Option<usize>, n: usize, ends: &[Option<(usize, usize)>]) -> Vec<bool> {
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(p, c) in ends.iter().flatten() {
        if let Some(list) = children.get_mut(p) {
            list.push(c);
        }
    }
    let mut seen = vec![false; n];
    let Some(root) = root else { return seen };
    let mut queue = VecDeque::from([root]);
    if let Some(s) = seen.get_mut(root) {
        *s = true;
    }
    while let Some(l) = queue.pop_front() {
        for &c in children.get(l).map(Vec::as_slice).unwrap_or(&[]) {
            if let Some(s) = seen.get_mut(c)
                && !*s
            {
                *s = true;
                queue.push_back(c);
            }
        }
    }
    seen
}
