#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| routes2report_fuzz::portfolio_json(data));
