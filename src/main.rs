//! The browser app's entry point (built by Trunk); natively it only says where the app runs.

#[cfg(target_arch = "wasm32")]
fn main() {
    fallgen::app::start();
}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    eprintln!("fallgen-app runs in the browser: ./scripts/serve builds it and serves it on 127.0.0.1");
}
