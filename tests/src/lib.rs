//! Cross-crate tests of stewart-gen live in `tests/tests/`; this library holds what they share:
//! [`architecture`], the scanner the tests of the workspace's own shape read the sources with, and
//! [`browser`], headless Chromium driven over the DevTools protocol for the animation page's test.

#![forbid(unsafe_code)]

pub mod architecture;
pub mod browser;
