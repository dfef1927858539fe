//! One integration-test binary (ripgrep style): each area is a module.

mod portfolio;
mod simulate;
mod util;
