//! Coverage-guided fuzzing of the saved-solution, checkpoint and form-factor cache readers: any
//! input must decode or fail with an error. Each input is read as it is (the checksum refuses
//! almost all) and again sealed with a valid checksum, so the parser behind it is reached.
#![no_main]

use radray_radiosity::persist::{decode, seal, FormFactorCache};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = decode(data);
    let _ = FormFactorCache::decode(data);
    let sealed = seal(data.to_vec());
    let _ = decode(&sealed);
    let _ = FormFactorCache::decode(&sealed);
});
