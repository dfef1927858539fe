//! One integration-test binary (ripgrep style): each area is a module.

mod simulate;
mod util;
mod validate;
