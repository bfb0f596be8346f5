//! Any bytes through the front end as `rnnc check` takes them: UTF-8 check, parse, check,
//! render every diagnostic. Nothing may panic, and every label must lie inside its file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rnnc::diag::render;
use rnnc::source::SourceMap;

fuzz_target!(|data: &[u8]| {
    let mut map = SourceMap::new();
    let Ok(text) = rnnc::syntax::decode(0, data) else {
        let id = map.add("fuzz.rnn", String::from_utf8_lossy(data).into_owned());
        if let Err(e) = rnnc::syntax::decode(id, data) {
            let _ = render(&e.to_diag(), &map, false);
        }
        return;
    };
    let id = map.add("fuzz.rnn", text);
    let diags = rnnc::sema::check_file(&mut map, id);
    for d in &diags {
        for l in &d.labels {
            let t = map.get(l.span.file).text.as_str();
            assert!(l.span.start <= l.span.end && l.span.end <= t.len(), "label outside its file: {d:?}");
            assert!(t.is_char_boundary(l.span.start) && t.is_char_boundary(l.span.end), "label cuts a char: {d:?}");
        }
        let _ = render(d, &map, false);
    }
});
