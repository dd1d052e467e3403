//! The operation counts of every generated method of model files, in the plain and prepared forms.
//!
//! ```text
//! cargo run -p furuta-codegen --example model_ops -- models/*.rs
//! ```
fn main() {
    for path in std::env::args().skip(1) {
        let source = match std::fs::read_to_string(&path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: {path}: {e}");
                std::process::exit(2);
            }
        };
        let file: syn::File = match syn::parse_str(&source) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("error: {path}: {e}");
                std::process::exit(2);
            }
        };
        for item in file.items {
            let syn::Item::Macro(m) = item else { continue };
            let tokens = m.mac.tokens;
            let input = quote::quote!(::furuta_core; #tokens);
            match furuta_codegen::derive(input) {
                Ok(d) => {
                    println!("{path}");
                    for (name, ops) in &d.ops {
                        println!(
                            "  {name:<36} {:>5} ({}+ {}× {}÷ {}√)",
                            ops.total(),
                            ops.add,
                            ops.mul,
                            ops.div,
                            ops.sqrt
                        );
                    }
                }
                Err(e) => {
                    eprintln!("error: {path}: {e}");
                    std::process::exit(1);
                }
            }
        }
    }
}
