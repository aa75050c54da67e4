//! Cross-crate tests of stewart-gen live in `tests/tests/`; this library holds what they share:
//! [`architecture`], the scanner the tests of the workspace's own shape read the sources with.

#![forbid(unsafe_code)]

pub mod architecture;
