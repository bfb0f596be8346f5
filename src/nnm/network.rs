//! One NeuraBASE-style network: an array of fixed-size neuron records (seed 002, Table 1).
//!
//! An *elemental* neuron stands for one event value (a CoP reading, an angle increment, a
//! reference to a neuron of another network); it has no head. A *structural* neuron `(head,
//! tail)` stands for "head, then tail": a sequence or an association is a chain of such pairs.
//! The children of a neuron (the neurons whose head it is) form a singly linked list:
//! `successor` points at the first, each child's `next` at the following one, so looking a pair
//! up walks that list. Index 0 is the null neuron, never used.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A neuron's index in its network; 0 is none.
pub type Id = u32;

/// One neuron record (seed Table 1). `weight` and `flags` are used by controller neurons only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Neuron {
    /// The initiating neuron (0 for an elemental neuron).
    pub head: Id,
    /// The associated neuron (for an elemental neuron: 0; its value is in the network's table).
    pub tail: Id,
    /// The first neuron whose head is this one.
    pub successor: Id,
    /// The next neuron with the same head as this one.
    pub next: Id,
    /// Frequency/weight of a controller neuron.
    pub weight: i32,
    /// Overshoot/undershoot flags of a controller neuron ([`OVERSHOOT`], [`UNDERSHOOT`]).
    pub flags: u16,
}

/// Flag: the last move this controller neuron issued carried the CoP past its target.
pub const OVERSHOOT: u16 = 1;
/// Flag: the last move this controller neuron issued ended short of its target.
pub const UNDERSHOOT: u16 = 2;

/// A network: the records and, for elemental neurons, the value each stands for.
///
/// In a file it is `{"neurons": [[head, tail, successor, next, weight, flags], ...],
/// "elementals": [[value, id], ...]}`, the first record being neuron 1; loading checks every link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "NetworkFile", try_from = "NetworkFile")]
pub struct Network {
    /// The records; `neurons[0]` is the null neuron.
    neurons: Vec<Neuron>,
    /// Elemental neuron of each event value.
    elementals: BTreeMap<i64, Id>,
}

impl Default for Network {
    fn default() -> Self {
        Self::new()
    }
}

impl Network {
    /// An empty network.
    pub fn new() -> Self {
        Network { neurons: vec![Neuron::default()], elementals: BTreeMap::new() }
    }

    /// Neurons in use (the null record not counted).
    pub fn len(&self) -> usize {
        self.neurons.len() - 1
    }

    /// Whether no neuron has been made yet.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The record of `id` (the null record for an id out of range).
    pub fn get(&self, id: Id) -> &Neuron {
        self.neurons.get(id as usize).unwrap_or(&self.neurons[0])
    }

    /// The elemental neuron of `value`, made if it does not exist yet.
    pub fn elemental(&mut self, value: i64) -> Id {
        if let Some(&id) = self.elementals.get(&value) {
            return id;
        }
        let id = self.push(Neuron::default());
        self.elementals.insert(value, id);
        id
    }

    /// The elemental neuron of `value`, if it exists.
    pub fn find_elemental(&self, value: i64) -> Option<Id> {
        self.elementals.get(&value).copied()
    }

    /// The value an elemental neuron stands for.
    pub fn value_of(&self, id: Id) -> Option<i64> {
        self.elementals.iter().find(|(_, v)| **v == id).map(|(k, _)| *k)
    }

    fn push(&mut self, n: Neuron) -> Id {
        let id = self.neurons.len() as Id;
        self.neurons.push(n);
        id
    }

    /// The children of `head`: every neuron whose head it is, newest first.
    pub fn children(&self, head: Id) -> Children<'_> {
        Children { net: self, at: self.get(head).successor }
    }

    /// The structural neuron `(head, tail)`, if it exists: a walk along head's children.
    pub fn find(&self, head: Id, tail: Id) -> Option<Id> {
        if head == 0 {
            return None;
        }
        self.children(head).find(|&c| self.get(c).tail == tail)
    }

    /// The structural neuron `(head, tail)`, made (as head's newest child) if it does not exist.
    pub fn pair(&mut self, head: Id, tail: Id) -> Id {
        if let Some(id) = self.find(head, tail) {
            return id;
        }
        let next = self.get(head).successor;
        let id = self.push(Neuron { head, tail, next, ..Neuron::default() });
        self.neurons[head as usize].successor = id;
        id
    }

    /// Mutable access to a record (controller weights and flags); `None` for the null id.
    pub fn get_mut(&mut self, id: Id) -> Option<&mut Neuron> {
        if id == 0 { None } else { self.neurons.get_mut(id as usize) }
    }

    /// Learns the sequence `events` (newest first), returning the neuron of each prefix: `[e0]`,
    /// `[e0 e1]`, ... — so a history and every shorter history ending at the same moment.
    pub fn learn_sequence(&mut self, events: &[i64]) -> Vec<Id> {
        let mut out = Vec::with_capacity(events.len());
        let mut node = 0;
        for (k, &e) in events.iter().enumerate() {
            let el = self.elemental(e);
            node = if k == 0 { el } else { self.pair(node, el) };
            out.push(node);
        }
        out
    }

    /// The longest prefix of `events` (newest first) that the network knows: the neuron of each
    /// known prefix, shortest first (empty when not even the newest event is known).
    pub fn match_sequence(&self, events: &[i64]) -> Vec<Id> {
        let mut out = Vec::with_capacity(events.len());
        let mut node = 0;
        for (k, &e) in events.iter().enumerate() {
            let Some(el) = self.find_elemental(e) else { break };
            let found = if k == 0 { Some(el) } else { self.find(node, el) };
            match found {
                Some(n) => {
                    node = n;
                    out.push(n);
                }
                None => break,
            }
        }
        out
    }

    /// Checks the records' links (after loading a file): every index in range, every child's head
    /// the neuron whose list it is on, no list longer than the network. `Err` says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.neurons.len();
        if n == 0 {
            return Err("no null record".into());
        }
        for (i, r) in self.neurons.iter().enumerate().skip(1) {
            for (what, v) in [("head", r.head), ("tail", r.tail), ("successor", r.successor), ("next", r.next)] {
                if v as usize >= n {
                    return Err(format!("neuron {i}: {what} {v} is out of range (the network has {} neurons)", n - 1));
                }
            }
            let mut seen = 0usize;
            let mut c = r.successor;
            while c != 0 {
                if self.neurons[c as usize].head as usize != i {
                    return Err(format!("neuron {c} is on the child list of {i} but its head is another neuron"));
                }
                seen += 1;
                if seen > n {
                    return Err(format!("the child list of neuron {i} loops"));
                }
                c = self.neurons[c as usize].next;
            }
        }
        for (v, &id) in &self.elementals {
            if id == 0 || id as usize >= n || self.neurons[id as usize].head != 0 {
                return Err(format!("the elemental neuron of value {v} ({id}) is not an elemental record"));
            }
        }
        Ok(())
    }
}

/// A network as it is written to a file.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct NetworkFile {
    neurons: Vec<(Id, Id, Id, Id, i32, u16)>,
    elementals: Vec<(i64, Id)>,
}

impl From<Network> for NetworkFile {
    fn from(n: Network) -> Self {
        NetworkFile {
            neurons: n.neurons[1..].iter().map(|r| (r.head, r.tail, r.successor, r.next, r.weight, r.flags)).collect(),
            elementals: n.elementals.into_iter().collect(),
        }
    }
}

impl TryFrom<NetworkFile> for Network {
    type Error = String;
    fn try_from(f: NetworkFile) -> Result<Self, String> {
        let mut neurons = vec![Neuron::default()];
        neurons.extend(f.neurons.into_iter().map(|(head, tail, successor, next, weight, flags)| Neuron {
            head,
            tail,
            successor,
            next,
            weight,
            flags,
        }));
        let mut elementals = BTreeMap::new();
        for (v, id) in f.elementals {
            if elementals.insert(v, id).is_some() {
                return Err(format!("value {v} has two elemental neurons"));
            }
        }
        let net = Network { neurons, elementals };
        net.validate()?;
        Ok(net)
    }
}

/// Iterator over a neuron's children ([`Network::children`]).
pub struct Children<'a> {
    net: &'a Network,
    at: Id,
}

impl Iterator for Children<'_> {
    type Item = Id;
    fn next(&mut self) -> Option<Id> {
        if self.at == 0 {
            return None;
        }
        let id = self.at;
        self.at = self.net.get(id).next;
        Some(id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_found_along_the_child_list_and_made_once() {
        let mut net = Network::new();
        let a = net.elemental(1);
        let b = net.elemental(2);
        let c = net.elemental(3);
        assert_eq!(net.len(), 3);
        let ab = net.pair(a, b);
        let ac = net.pair(a, c);
        assert_eq!(net.pair(a, b), ab, "an existing pair is found, not made again");
        assert_eq!(net.len(), 5);
        assert_eq!(net.find(a, c), Some(ac));
        assert_eq!(net.find(b, a), None);
        // Newest first: a's successor is (a, c), whose next is (a, b).
        assert_eq!(net.get(a).successor, ac);
        assert_eq!(net.get(ac).next, ab);
        assert_eq!(net.children(a).collect::<Vec<_>>(), vec![ac, ab]);
        assert_eq!(net.get(ab).head, a);
        assert_eq!(net.get(ab).tail, b);
        assert_eq!(net.value_of(c), Some(3));
        assert!(net.validate().is_ok());
    }

    #[test]
    fn a_learned_sequence_holds_every_prefix() {
        let mut net = Network::new();
        let ids = net.learn_sequence(&[5, 4, 4]);
        // Two elementals (5, 4), then (5,4) and ((5,4),4).
        assert_eq!(net.len(), 4);
        assert_eq!(ids.len(), 3);
        assert_eq!(net.get(ids[2]).head, ids[1]);
        assert_eq!(net.get(ids[1]).head, ids[0]);
        assert_eq!(net.learn_sequence(&[5, 4, 4]), ids, "a known sequence makes nothing new");
        assert_eq!(net.len(), 4);
    }

    #[test]
    fn the_longest_match_stops_at_the_first_unknown_event() {
        let mut net = Network::new();
        let known = net.learn_sequence(&[1, 2, 3]);
        net.learn_sequence(&[1, 7]);
        assert_eq!(net.match_sequence(&[1, 2, 3]), known);
        assert_eq!(net.match_sequence(&[1, 2, 9]), known[..2].to_vec(), "stops before the unknown 9");
        assert_eq!(net.match_sequence(&[1, 3, 2]), known[..1].to_vec(), "(1, 3) was never seen");
        assert!(net.match_sequence(&[9, 1, 2]).is_empty(), "the newest event must be known");
        // A prefix match is not a subsequence match: [2, 3] occurs inside [1, 2, 3], but as an
        // older part of it, not as a history that ends now.
        assert_eq!(net.match_sequence(&[2, 3]).len(), 1);
    }

    #[test]
    fn a_network_survives_its_file_format_and_a_damaged_one_is_refused() {
        let mut net = Network::new();
        net.learn_sequence(&[3, -1, 2]);
        let c = net.pair(1, 2);
        net.get_mut(c).unwrap().weight = -4;
        let text = serde_json::to_string(&net).unwrap();
        assert!(text.starts_with("{\"neurons\":[[0,0,"), "{text}");
        let back: Network = serde_json::from_str(&text).unwrap();
        assert_eq!(back, net);
        let broken = text.replacen("[[0,0,", "[[0,0,77", 1);
        let err = serde_json::from_str::<Network>(&broken).unwrap_err().to_string();
        assert!(err.contains("out of range"), "{err}");
    }

    #[test]
    fn validate_catches_broken_links() {
        let mut net = Network::new();
        let a = net.elemental(1);
        let b = net.elemental(2);
        net.pair(a, b);
        let mut bad = net.clone();
        bad.neurons[3].head = b;
        assert!(bad.validate().unwrap_err().contains("head"));
        let mut bad = net.clone();
        bad.neurons[1].successor = 99;
        assert!(bad.validate().unwrap_err().contains("out of range"));
        let mut bad = net.clone();
        bad.neurons[3].next = 3;
        assert!(bad.validate().unwrap_err().contains("loops"));
    }
}
