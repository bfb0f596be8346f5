//! The commands on the session's circuits: `:load`, `:reload`, `:use`, `:new`, `:del`, `:show`,
//! `:save`, `:check`, `:graph`.

use super::*;

impl Session {
    pub(super) fn load(&mut self, rest: &str, reload: bool, out: &mut Output) {
        let path = if reload {
            if !rest.is_empty() {
                return self.usage(out, "`:reload` takes no argument", command::usage(Cmd::Reload));
            }
            match &self.loaded {
                Some(p) => p.clone(),
                None => return self.usage(out, "no file loaded yet", command::usage(Cmd::Load)),
            }
        } else {
            if rest.is_empty() {
                return self.usage(out, "`:load` needs a file", command::usage(Cmd::Load));
            }
            PathBuf::from(rest)
        };
        let id = match crate::syntax::read_file(&mut self.map, &path) {
            Ok(id) => id,
            Err(d) => return self.emit(out, &d),
        };
        let defs = match store::parse_blocks(id, &self.map.get(id).text.clone()) {
            Ok(d) => d,
            Err(diags) => {
                for d in &diags {
                    self.emit(out, d);
                }
                return;
            }
        };
        if defs.is_empty() {
            self.emit(out, &CheckError::NoCircuit { span: Span::new(id, 0, 0) }.to_diag());
            return;
        }
        self.save_undo();
        let names: Vec<String> = defs.iter().map(|d| d.name().to_string()).collect();
        let keep = reload.then(|| self.current().to_string());
        self.put_circuits(defs, keep);
        self.loaded = Some(path.clone());
        self.recheck_into(out);
        out.say(format!(
            "{} {}: {}",
            if reload { "reloaded" } else { "loaded" },
            path.display(),
            names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
        ));
        self.describe(out, &[self.current().to_string()]);
    }

    pub(super) fn use_circuit(&mut self, rest: &str, new: bool, out: &mut Output) {
        let cmd = if new { Cmd::New } else { Cmd::Use };
        if rest.is_empty() && !new {
            let list: Vec<String> = self
                .state
                .circuits
                .iter()
                .enumerate()
                .map(|(i, c)| if i == self.state.current { format!("{} (current)", c.name()) } else { c.name().into() })
                .collect();
            out.say(format!("circuits: {}", list.join(", ")));
            return;
        }
        if !is_name(rest) {
            return self.usage(out, format!("`{rest}` is not a circuit name"), command::usage(cmd));
        }
        let at = self.state.circuits.iter().position(|c| c.name() == rest);
        match (at, new) {
            (Some(_), true) => {
                self.usage(out, format!("circuit `{rest}` exists already"), "`:use NAME` switches to it");
            }
            (None, false) => {
                let s = suggest(rest, self.state.circuits.iter().map(|c| c.name()));
                let help = match s {
                    Some(s) => format!("did you mean `{s}`? (`:new {rest}` starts an empty circuit)"),
                    None => format!("`:use` lists the circuits; `:new {rest}` starts an empty one"),
                };
                self.emit(out, &Diag::error("rnnc::repl", format!("no circuit `{rest}` in this session")).help(help));
            }
            (Some(i), false) => {
                self.state.current = i;
                self.sets.clear();
                self.weights = None;
                self.recheck_into(out);
                self.describe(out, &[rest.to_string()]);
            }
            (None, true) => {
                self.save_undo();
                self.state.circuits.push(CircuitDef::empty(rest));
                self.state.current = self.state.circuits.len() - 1;
                self.pristine = false;
                self.sets.clear();
                self.weights = None;
                self.recheck_into(out);
                out.say(format!("new empty circuit `{rest}`"));
            }
        }
    }

    pub(super) fn del(&mut self, rest: &str, out: &mut Output) {
        if rest.is_empty() {
            return self.usage(out, "`:del` needs a name", command::usage(Cmd::Del));
        }
        let cur = self.state.current;
        let before = self.state.clone();
        let mut removed = Vec::new();
        for name in rest.split_whitespace() {
            let r = self.state.circuits[cur].remove(name);
            if r.is_empty() {
                let names = self.state.circuits[cur].stmts.iter().map(|s| s.key.name());
                let help = match suggest(name, names) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => "`:show` lists the statements".into(),
                };
                self.state = before;
                let msg = format!("circuit `{}` has no statement for `{name}`", self.current());
                return self.emit(out, &Diag::error("rnnc::repl", msg).help(help));
            }
            self.sets.retain(|(n, _)| n != name);
            removed.extend(r);
        }
        self.undo.push(before);
        self.recheck_into(out);
        let list: Vec<String> = removed
            .iter()
            .map(|k| match k {
                Key::Decl(n) => format!("the declaration of `{n}`"),
                Key::Eq(n) => format!("the equation of `{n}`"),
            })
            .collect();
        out.say(format!("removed {}", list.join(", ")));
    }

    pub(super) fn graph(&mut self, rest: &str, out: &mut Output) {
        let Some(c) = &self.circuit else { return self.no_circuit(out) };
        let dot = ir::to_dot(c);
        if rest.is_empty() {
            out.text.push_str(&dot);
            return;
        }
        match crate::atomic::write(Path::new(rest), dot.as_bytes()) {
            Ok(()) => out.say(format!("wrote the DOT graph of `{}` to {rest}", c.name)),
            Err(e) => {
                let d = Diag::error("rnnc::io", format!("cannot write `{rest}`: {e}"))
                    .help("check that the directory exists and is writable");
                self.emit(out, &d);
            }
        }
    }

    pub(super) fn check(&mut self, out: &mut Output) {
        let diags = self.recheck();
        for d in &diags {
            self.emit(out, d);
        }
        if let Some(c) = &self.circuit {
            out.say(format!("ok: {}; current `{}`: {}", self.circuit_list(), c.name, sizes(c)));
        }
    }

    pub(super) fn circuit_list(&self) -> String {
        let n = self.state.circuits.len();
        format!("{n} circuit{}", if n == 1 { "" } else { "s" })
    }

    pub(super) fn show(&mut self, rest: &str, out: &mut Output) {
        let name = if rest.is_empty() { self.current().to_string() } else { rest.to_string() };
        match self.state.circuits.iter().find(|c| c.name() == name) {
            Some(c) => out.text.push_str(&c.source()),
            None => self.usage(out, format!("no circuit `{name}` in this session"), "`:use` lists the circuits"),
        }
    }

    pub(super) fn save(&mut self, rest: &str, out: &mut Output) {
        if rest.is_empty() {
            return self.usage(out, "`:save` needs a file", command::usage(Cmd::Save));
        }
        let mut text: Vec<String> = self.state.circuits.iter().map(CircuitDef::source).collect();
        // `:set` values are the session's, not the circuits': keep them as a note in the file.
        let sets: Vec<String> = self.sets.iter().map(|(n, v)| format!("{n}={}", short(*v))).collect();
        if !sets.is_empty() {
            text.insert(
                0,
                format!("// `:set {}` was in effect when this was saved (not part of the circuits)\n", sets.join(" ")),
            );
        }
        match crate::atomic::write(Path::new(rest), text.join("\n").as_bytes()) {
            Ok(()) => {
                out.say(format!("saved {} to {rest}", self.circuit_list()));
                if !sets.is_empty() {
                    out.say(format!(
                        "note: the `:set` values ({}) are not in the circuits' text; the file's first line records them, and `:set {}` after `:load` brings them back",
                        sets.join(", "),
                        sets.join(" ")
                    ));
                }
            }
            Err(e) => {
                let d = Diag::error("rnnc::io", format!("cannot write `{rest}`: {e}"))
                    .help("check that the directory exists and is writable");
                self.emit(out, &d);
            }
        }
    }

    /// `:two_way [on|off]`: marks the current circuit `@two_way` (or not), as the attribute on a
    /// `circuit` block would; without an argument, says which it is.
    pub(super) fn two_way(&mut self, rest: &str, out: &mut Output) {
        let cur = self.state.current;
        let marked = self.state.circuits[cur].attrs.iter().any(|a| a.text == "two_way");
        let want = match rest {
            "" => {
                let is = if marked { "is" } else { "is not" };
                return out.say(format!("circuit `{}` {is} `@two_way` (`:two_way on|off`)", self.current()));
            }
            "on" => true,
            "off" => false,
            _ => {
                return self.usage(
                    out,
                    format!("`:two_way` takes on or off, not `{rest}`"),
                    command::usage(Cmd::TwoWay),
                );
            }
        };
        if want == marked {
            let is = if marked { "is already" } else { "is not" };
            return out.say(format!("circuit `{}` {is} `@two_way`", self.current()));
        }
        self.save_undo();
        let attrs = &mut self.state.circuits[cur].attrs;
        if want {
            attrs.push(store::Piece { text: "two_way".to_string(), origin: None });
        } else {
            attrs.retain(|a| a.text != "two_way");
        }
        self.pristine = false;
        self.recheck_into(out);
        let now = if want { "now `@two_way`: products within a loop are allowed" } else { "no longer `@two_way`" };
        out.say(format!("circuit `{}` is {now}", self.current()));
    }
}
