//! Reading vertex attributes with radray's own decoding: every component type and the
//! `normalized` flag (core glTF's normalized bytes and shorts, and `KHR_mesh_quantization`'s
//! integer positions, normals and texture coordinates), strided and interleaved views, and
//! sparse substitution. The gltf crate's typed readers assume one type per semantic (a float
//! POSITION), so they are used here only for indices.

use gltf::accessor::DataType;

use crate::{Error, ErrorKind};

/// The elements of `acc` as `N` floats each: normalized integers mapped to [0, 1] or [-1, 1] as
/// glTF says, other integers taken as their values. Views and sparse parts were bounds-checked
/// against their declared lengths when the file was opened; a read past an actual buffer is still
/// an error here, never a panic. `what` names the attribute in messages.
pub(crate) fn read_floats<const N: usize>(acc: &gltf::Accessor, buffers: &[gltf::buffer::Data], what: &str) -> Result<Vec<[f32; N]>, Error> {
    let bad = |msg: String| Error::new(ErrorKind::Invalid, what, format!("accessors[{}] {msg}", acc.index()));
    if acc.dimensions().multiplicity() != N {
        return Err(bad(format!("has {} components; {N} are needed", acc.dimensions().multiplicity())));
    }
    let (ty, normalized) = (acc.data_type(), acc.normalized());
    let size = ty.size();
    let element = size * N;
    let decode = |bytes: &[u8]| -> [f32; N] {
        std::array::from_fn(|k| component(ty, normalized, &bytes[k * size..(k + 1) * size]))
    };
    let count = acc.count();
    let mut out = vec![[0.0f32; N]; count];
    if let Some(view) = acc.view() {
        let data = view_bytes(&view, buffers).ok_or_else(|| bad("lies outside its buffer".into()))?;
        let stride = view.stride().unwrap_or(element);
        for (i, o) in out.iter_mut().enumerate() {
            let at = acc.offset() + i * stride;
            let bytes = data.get(at..at + element).ok_or_else(|| bad(format!("element {i} lies outside bufferViews[{}]", view.index())))?;
            *o = decode(bytes);
        }
    }
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        let indices = sparse.indices();
        let index_view = view_bytes(&indices.view(), buffers).ok_or_else(|| bad("sparse indices lie outside their buffer".into()))?;
        let index_size = match indices.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        let values = sparse.values();
        let value_view = view_bytes(&values.view(), buffers).ok_or_else(|| bad("sparse values lie outside their buffer".into()))?;
        for k in 0..n {
            let at = indices.offset() + k * index_size;
            let raw = index_view.get(at..at + index_size).ok_or_else(|| bad(format!("sparse index {k} lies outside its view")))?;
            let index = raw.iter().rev().fold(0usize, |acc, &b| acc << 8 | b as usize);
            let slot = out.get_mut(index).ok_or_else(|| bad(format!("sparse index {index} is past its {count} elements")))?;
            let at = values.offset() + k * element;
            *slot = decode(value_view.get(at..at + element).ok_or_else(|| bad(format!("sparse value {k} lies outside its view")))?);
        }
    }
    Ok(out)
}

/// The bytes of a buffer view, if they lie inside its buffer's data.
fn view_bytes<'a>(view: &gltf::buffer::View, buffers: &'a [gltf::buffer::Data]) -> Option<&'a [u8]> {
    buffers.get(view.buffer().index())?.0.get(view.offset()..view.offset() + view.length())
}

/// One component, little-endian, as glTF's accessor rules read it.
fn component(ty: DataType, normalized: bool, b: &[u8]) -> f32 {
    match ty {
        DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        DataType::I8 => {
            let v = b[0] as i8 as f32;
            if normalized { (v / 127.0).max(-1.0) } else { v }
        }
        DataType::U8 => {
            let v = b[0] as f32;
            if normalized { v / 255.0 } else { v }
        }
        DataType::I16 => {
            let v = i16::from_le_bytes([b[0], b[1]]) as f32;
            if normalized { (v / 32767.0).max(-1.0) } else { v }
        }
        DataType::U16 => {
            let v = u16::from_le_bytes([b[0], b[1]]) as f32;
            if normalized { v / 65535.0 } else { v }
        }
        DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
    }
}
