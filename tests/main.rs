//! One integration-test binary (ripgrep style): each area is a module.

mod ltm;
mod simulate;
mod study;
mod util;
