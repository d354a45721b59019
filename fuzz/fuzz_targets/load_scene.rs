//! Coverage-guided fuzzing of the glTF/GLB loader: any input must load or fail with an error.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = radray_scene::load_slice(data, "fuzz.glb", None);
});
