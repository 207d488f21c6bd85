//! The glTF buffer being built: 4-byte-aligned views appended to one binary buffer, and the
//! accessors over them, shared by the mesh and the animation encoders.

use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

/// Builds the buffer: each `push` appends 4-byte-aligned data and returns a view.
pub(super) struct BufferBuilder {
    pub(super) data: Vec<u8>,
    pub(super) views: Vec<json::buffer::View>,
}

impl BufferBuilder {
    pub(super) fn push(
        &mut self,
        bytes: &[u8],
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::buffer::View> {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let view = json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(self.data.len())),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        };
        self.data.extend_from_slice(bytes);
        self.views.push(view);
        json::Index::new(self.views.len() as u32 - 1)
    }
}

/// An accessor of `count` elements over `view`, with optional bounds.
pub(super) fn accessor(
    view: json::Index<json::buffer::View>,
    count: usize,
    component: json::accessor::ComponentType,
    type_: json::accessor::Type,
    min_max: Option<(Vec<f32>, Vec<f32>)>,
) -> json::Accessor {
    let (min, max) = match min_max {
        Some((lo, hi)) => (Some(json::Value::from(lo)), Some(json::Value::from(hi))),
        None => (None, None),
    };
    json::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(count),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(type_),
        min,
        max,
        name: None,
        normalized: false,
        sparse: None,
    }
}
