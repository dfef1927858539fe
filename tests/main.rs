//! One integration-test binary (ripgrep style): each area is a module.

mod cli;
mod drives;
mod glitches;
mod epa;
mod hardening;
mod layers;
mod ltm;
mod osm;
mod noisy_drive;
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
