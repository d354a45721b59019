//! Coverage-guided fuzzing of the saved-solution / checkpoint reader: any input must decode or
//! fail with an error.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = radray_radiosity::persist::decode(data);
});
