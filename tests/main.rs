//! One integration-test binary (ripgrep style): each area is a module.

mod ltm;
mod report;
mod simulate;
mod util;
