//! One integration-test binary (ripgrep style): each area is a module.

mod drives;
mod cli;
mod ltm;
mod portfolio;
mod report;
mod routes;
mod simulate;
mod study;
mod util;
mod validate;
