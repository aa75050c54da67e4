//! Cross-crate tests of stewart-gen live in `tests/tests/`; this library holds what they share.

#![forbid(unsafe_code)]

pub mod browser;
