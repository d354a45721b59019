//! radray's scene generator: the glTF scenes in `scenes/` are made by code, so anyone can rebuild
//! them (`cargo run -p radray-scenegen -- scenes/`) and tests can build variants on the fly.
//!
//! [`GltfBuilder`] writes GLB files; the functions in [`scenes`] define each named scene.

mod gltf_writer;
pub mod office;
pub mod random;
pub mod scenes;

pub use gltf_writer::{glb_from_json_bytes, glb_from_parts, AnimTarget, CameraDef, ChannelDef, GltfBuilder, LightDef, MaterialDef, TextureDef, WalkKey};
