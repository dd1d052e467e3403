//! The shipped model files (the registry of `models/lib.rs`) through the whole pipeline, called
//! as a library.

mod registry;

use std::collections::BTreeSet;
use std::time::Instant;

/// Every model file beside `models/lib.rs` is in the registry and every registry entry has its
/// file, so that a new model is listed, tested, fuzzed and benchmarked.
#[test]
fn every_model_file_is_registered() {
    let files: BTreeSet<String> = std::fs::read_dir(registry::models_dir())
        .expect("the models folder")
        .map(|e| {
            e.expect("a folder entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .filter(|f| f.ends_with(".rs") && f != "lib.rs")
        .collect();
    let shipped = registry::shipped();
    let registered: BTreeSet<String> = shipped.iter().map(|m| format!("{}.rs", m.module)).collect();
    assert_eq!(registered.len(), shipped.len(), "a module registered twice");
    let names: BTreeSet<&str> = shipped.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names.len(), shipped.len(), "a name registered twice");
    for f in files.difference(&registered) {
        panic!("models/{f} is not in the for_each_model! list of models/lib.rs");
    }
    for f in registered.difference(&files) {
        panic!("models/lib.rs registers {f}, which does not exist");
    }
    for m in &shipped {
        let decl = format!("model {}", m.type_name);
        assert!(
            m.source().contains(&decl),
            "models/{}.rs does not declare `{decl}`, the type its registry line names",
            m.module
        );
    }
}

#[test]
fn shipped_models_derive_and_emit_valid_rust() {
    for model in registry::shipped() {
        let file = format!("{}.rs", model.module);
        let input = model.input();
        let t = Instant::now();
        let d = furuta_codegen::derive(input).expect("the shipped models are valid");
        let ms = t.elapsed().as_secs_f64() * 1e3;
        eprintln!("{file}: derived and emitted in {ms:.2} ms");
        syn::parse2::<syn::File>(d.tokens).expect("the expansion parses as Rust");
        assert!(d.text.contains("T = ") && d.latex.contains("\\begin{aligned}"));
        let fd = d
            .ops
            .iter()
            .find(|(n, _)| n == "forward_dynamics")
            .expect("forward dynamics");
        assert_eq!(fd.1.sqrt, 0, "no square roots");
        // One division per pivot, and one per derived parameter (`1/Rm` of the lab model).
        assert!(
            fd.1.div <= 5,
            "one division per pivot and derived parameter"
        );
    }
}
