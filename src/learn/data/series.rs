//! Time series as CSV: `t,NAME,...` with one row per sample, read with spans and written back.
//!
//! The same layout as `rnnc run --inputs` reads (`src/cli/inputs.rs`), but not tied to a
//! circuit's input ports: training data name inputs and targets alike, and the mapping of columns
//! to neurons is the caller's. What is written here reads back to the same `f64`s.

use crate::diag::Diag;
use crate::ir::format_number;
use crate::source::{FileId, SourceMap, Span};

/// The diagnostic code of every error in a series file.
pub const CODE: &str = "rnnc::series_csv";

/// A time series: named columns sampled at strictly increasing times.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The column names after `t`.
    pub names: Vec<String>,
    /// The sample times.
    pub times: Vec<f64>,
    /// `rows[k][j]`: column j at `times[k]`.
    pub rows: Vec<Vec<f64>>,
    /// Where each row is in its file (empty for a series made in memory).
    pub row_spans: Vec<Span>,
    /// Where the header is (`None` for a series made in memory).
    pub header_span: Option<Span>,
}

impl Series {
    /// A series made in memory.
    pub fn new(names: Vec<String>, times: Vec<f64>, rows: Vec<Vec<f64>>) -> Self {
        Series { names, times, rows, row_spans: Vec::new(), header_span: None }
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The series as CSV text (`t,NAME,...`), each number in its shortest exact form.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("t");
        for n in &self.names {
            out.push(',');
            out.push_str(n);
        }
        out.push('\n');
        for (t, row) in self.times.iter().zip(&self.rows) {
            out.push_str(&format_number(*t));
            for v in row {
                out.push(',');
                out.push_str(&format_number(*v));
            }
            out.push('\n');
        }
        out
    }
}

/// Reads file `file` of `map` as `t,NAME,...` rows. The first error stops the read (a broken
/// row usually breaks the ones after it too); it points at its line.
pub fn parse(map: &SourceMap, file: FileId) -> Result<Series, Diag> {
    let text = map.get(file).text.clone();
    let mut reader =
        csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let err = |span: Span, msg: String, help: &str| Diag::error(CODE, msg).label(span, "here").help(help);
    let line_span = |pos: Option<&csv::Position>| {
        let mut start = pos.map_or(0, |p| p.byte() as usize).min(text.len());
        while !text.is_char_boundary(start) {
            start -= 1;
        }
        let end = text[start..].find('\n').map_or(text.len(), |e| start + e);
        Span::new(file, start, end)
    };
    let mut records = reader.records();
    let header = match records.next() {
        Some(Ok(h)) => h,
        Some(Err(e)) => {
            return Err(err(
                line_span(e.position()),
                format!("cannot read the header: {e}"),
                "the first line is `t,NAME,...`",
            ));
        }
        None => return Err(err(Span::new(file, 0, 0), "the file is empty".into(), "the first line is `t,NAME,...`")),
    };
    let hspan = line_span(header.position());
    if header.get(0) != Some("t") {
        return Err(err(hspan, "the first column must be `t`".into(), "write the header as `t,NAME,...`"));
    }
    let names: Vec<String> = header.iter().skip(1).map(str::to_string).collect();
    for (k, n) in names.iter().enumerate() {
        if n.is_empty() || n == "t" || names[..k].contains(n) {
            let what = if n.is_empty() { "an empty column name".to_string() } else { format!("column `{n}` twice") };
            return Err(err(hspan, format!("the header has {what}"), "give every column its own name"));
        }
    }
    let mut series =
        Series { names, times: Vec::new(), rows: Vec::new(), row_spans: Vec::new(), header_span: Some(hspan) };
    let width = header.len();
    for rec in records {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                return Err(err(
                    line_span(e.position()),
                    format!("bad CSV row: {e}"),
                    "every row has as many fields as the header",
                ));
            }
        };
        let span = line_span(rec.position());
        if rec.len() != width {
            return Err(err(
                span,
                format!("this row has {} fields but the header has {width}", rec.len()),
                "give every row a value for every column",
            ));
        }
        let mut row = Vec::with_capacity(width);
        for field in rec.iter() {
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => row.push(v),
                _ => {
                    return Err(err(
                        span,
                        format!("`{field}` is not a finite number"),
                        "fields are numbers like 0.5 or 1e-3",
                    ));
                }
            }
        }
        if series.times.last().is_some_and(|&last| row[0] <= last) {
            return Err(err(
                span,
                format!("time {} does not come after the previous row's", row[0]),
                "rows go in strictly increasing time",
            ));
        }
        series.times.push(row[0]);
        series.rows.push(row[1..].to_vec());
        series.row_spans.push(span);
    }
    Ok(series)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn read(text: &str) -> (SourceMap, Result<Series, Diag>) {
        let mut map = SourceMap::new();
        let file = map.add("s.csv", text);
        let r = parse(&map, file);
        (map, r)
    }

    #[test]
    fn writes_and_reads_back_exactly() {
        let s = Series::new(
            vec!["a".into(), "b".into()],
            vec![0.0, 1.0, 2.5],
            vec![vec![0.1, -1e-300], vec![1.0 / 3.0, 2.0], vec![f64::MAX, -0.0]],
        );
        let (_, r) = read(&s.to_csv());
        let back = r.unwrap();
        assert_eq!((back.names.clone(), back.times.clone(), back.rows.clone()), (s.names, s.times, s.rows));
        assert_eq!(back.column("b"), Some(1));
        assert_eq!(back.row_spans.len(), 3);
    }

    #[test]
    fn errors_point_at_their_line() {
        for (text, msg, line) in [
            ("", "the file is empty", ""),
            ("x,a\n", "the first column must be `t`", "x,a"),
            ("t,a,a\n", "the header has column `a` twice", "t,a,a"),
            ("t,\n", "the header has an empty column name", "t,"),
            ("t,a\n0,1\n1,2,3\n", "this row has 3 fields but the header has 2", "1,2,3"),
            ("t,a\n0,1\n1,nan\n", "`nan` is not a finite number", "1,nan"),
            ("t,a\n1,1\n1,2\n", "time 1 does not come after the previous row's", "1,2"),
        ] {
            let (map, r) = read(text);
            let d = r.unwrap_err();
            assert_eq!(d.message, msg);
            assert_eq!(map.snippet(d.labels[0].span), line, "{text:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

        #[test]
        fn random_csv_never_panics(text in "[t0-9a-z,.\\-eE\"\r\n é]{0,200}") {
            let (map, r) = read(&text);
            if let Err(d) = r {
                crate::fuzz::assert_spans_inside(&map, std::slice::from_ref(&d));
                assert!(crate::diag::render(&d, &map, false).contains(CODE));
            }
        }
    }
}
