//! One integration-test binary (ripgrep style): each area is a module.

mod ltm;
mod routes;
mod report;
mod simulate;
mod util;
mod validate;
