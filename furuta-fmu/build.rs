//! Strips the shared library's symbol table and debug information when it is linked (the
//! exported FMI functions stay in its dynamic symbol table), in every profile: an FMU is shipped
//! as it is built, and the debug information of its dependencies would multiply its size.

fn main() {
    println!("cargo:rustc-cdylib-link-arg=-Wl,--strip-all");
}
