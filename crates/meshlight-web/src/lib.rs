//! The viewer in a browser (wasm32 only; empty elsewhere).
#![cfg(target_arch = "wasm32")]
