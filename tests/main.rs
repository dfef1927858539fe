//! One integration-test binary (ripgrep style): each area is a module.

mod bounds;
mod cli;
mod drives;
mod glitches;
mod epa;
mod hardening;
mod injection;
mod layers;
mod ltm;
mod noisy_drive;
mod osm;
mod portfolio;
mod report;
mod road_load;
mod router;
mod routes;
mod scale;
mod simulate;
mod study;
mod util;
mod validate;
mod verdict;
