//! Cross-crate tests of stewart-gen live in `tests/tests/`; this library holds what they share:
//! [`architecture`], the scanner the tests of the workspace's own shape read the sources with,
//! [`browser`], headless Chromium driven over the DevTools protocol for the animation page's test,
//! and [`readme`], the README's numbers convention (fragments copied from `docs/evidence/`, no
//! measured number in prose).

#![forbid(unsafe_code)]

pub mod architecture;
pub mod browser;
pub mod readme;
