//! `:info NAME`: what a neuron, a param or an instance is, where it was written, who reads it.

use super::*;

impl Session {
    pub(super) fn info(&mut self, rest: &str, out: &mut Output) {
        if rest.is_empty() || rest.contains(char::is_whitespace) {
            return self.usage(out, "`:info` needs one name", command::usage(Cmd::Info));
        }
        if self.circuit.is_none() {
            return self.no_circuit(out);
        }
        let mut scratch = Output::new();
        let bound = self.bind(&mut scratch);
        let Some(c) = &self.circuit else { return };
        let shown = |v: f64, text: &str| {
            if text == format_number(v) || text == short(v) { String::new() } else { format!(" = {}", short(v)) }
        };
        let names = |ids: &[usize]| -> String {
            if ids.is_empty() {
                "nothing".into()
            } else {
                ids.iter().map(|&i| c.neurons[i].name.as_str()).collect::<Vec<_>>().join(", ")
            }
        };
        let mut s = String::new();
        if let Some(id) = c.neuron(rest) {
            let n = &c.neurons[id];
            let kind = match (n.role, n.output) {
                (Role::Input, _) => "input port (set from outside)",
                (Role::State, false) => "var, delayed (eps > 0)",
                (Role::State, true) => "output, delayed (eps > 0)",
                (Role::Dead, false) => "var, dead (eps = 0)",
                (Role::Dead, true) => "output, dead (eps = 0)",
            };
            let _ = writeln!(s, "{}: {kind}", n.name);
            if n.role != Role::Input {
                let eps = c.expr_to_string(n.eps);
                let e = bound.as_ref().map_or(String::new(), |b| shown(b.eps[id], &eps));
                let _ = writeln!(s, "  eps       {eps}{e}");
            }
            let init = c.expr_to_string(n.init);
            let i = bound.as_ref().map_or(String::new(), |b| shown(b.init[id], &init));
            let what = if n.role == Role::Input { "default" } else { "init" };
            let _ = writeln!(s, "  {what:<9} {init}{i}");
            match n.rhs {
                Some(rhs) => {
                    let _ = writeln!(s, "  equation  {} := {}", n.name, c.expr_to_string(rhs));
                    let _ = writeln!(s, "  reads     {}", names(&c.exprs.neurons_in(rhs)));
                }
                None if n.role == Role::Input => {}
                None => {
                    let _ = writeln!(s, "  equation  none: it holds its initial value");
                }
            }
            let _ = writeln!(s, "  read by   {}", names(&c.readers(id)));
            let _ = writeln!(s, "  declared  {}", self.place(n.span));
            if let Some(eq) = n.eq_span {
                let _ = writeln!(s, "  defined   {}", self.place(eq));
            }
            if let Some(t) = &self.result
                && let Some(j) = t.names.iter().position(|x| x == rest)
                && let Some(last) = t.t.last()
            {
                let v = t.row(t.rows() - 1)[j];
                let stale = if self.stale { ", before the last change" } else { "" };
                let _ = writeln!(s, "  last run  {} at t = {}{stale}", short(v), short(*last));
            }
        } else if let Some(id) = c.param(rest) {
            let p = &c.params[id];
            let value = c.expr_to_string(p.value);
            let v = bound.as_ref().map_or(String::new(), |b| format!(" = {}", short(b.params[id])));
            let set = if self.sets.iter().any(|(n, _)| n == rest) { " (set with `:set`)" } else { "" };
            let _ = writeln!(s, "{}: param{v}{set}", p.name);
            let _ = writeln!(s, "  default   {value}");
            let mut uses = Vec::new();
            let reads = |e: ir::ExprId| c.exprs.subtree(e).iter().any(|&x| c.exprs.get(x) == Expr::Param(id));
            for q in &c.params {
                if q.name != p.name && reads(q.value) {
                    uses.push(format!("{} (value)", q.name));
                }
            }
            for n in &c.neurons {
                let mut what = Vec::new();
                if reads(n.eps) {
                    what.push("eps");
                }
                if reads(n.init) {
                    what.push("init");
                }
                if n.rhs.is_some_and(reads) {
                    what.push("equation");
                }
                if !what.is_empty() {
                    uses.push(format!("{} ({})", n.name, what.join(", ")));
                }
            }
            let uses = if uses.is_empty() { "nothing".to_string() } else { uses.join(", ") };
            let _ = writeln!(s, "  used by   {uses}");
            let _ = writeln!(s, "  declared  {}", self.place(p.span));
        } else {
            let prefix = format!("{rest}.");
            let members: Vec<&str> =
                c.neurons.iter().map(|n| n.name.as_str()).filter(|n| n.starts_with(&prefix)).collect();
            if members.is_empty() {
                let all = c.neurons.iter().map(|n| n.name.as_str()).chain(c.params.iter().map(|p| p.name.as_str()));
                let help = match suggest(rest, all) {
                    Some(x) => format!("did you mean `{x}`?"),
                    None => format!("`{}` has {}", c.name, list_names(&self.result_names(), 12)),
                };
                let msg = format!("circuit `{}` has no neuron or param `{rest}`", c.name);
                return self.emit(out, &Diag::error("rnnc::unknown_name", msg).help(help));
            }
            let params: Vec<&str> =
                c.params.iter().map(|p| p.name.as_str()).filter(|n| n.starts_with(&prefix)).collect();
            let _ = writeln!(s, "{rest}: instance");
            let _ = writeln!(s, "  neurons   {}", members.join(", "));
            if !params.is_empty() {
                let _ = writeln!(s, "  params    {}", params.join(", "));
            }
        }
        out.merge(scratch);
        out.text.push_str(&s);
    }

    pub(super) fn result_names(&self) -> Vec<String> {
        self.circuit.as_ref().map(|c| c.neurons.iter().map(|n| n.name.clone()).collect()).unwrap_or_default()
    }

    /// `file:line:col` of a span.
    pub(super) fn place(&self, span: Span) -> String {
        let (line, col) = self.map.line_col(span.file, span.start);
        format!("{}:{line}:{col}", self.map.get(span.file).name)
    }
}
