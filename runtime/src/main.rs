//! `stewart`: check, evaluate and (later) simulate scenes.

fn main() {}
