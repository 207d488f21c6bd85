//! A small, bounded reader for the Python pickles that hold keypoint annotations: dicts, lists,
//! tuples, numbers, strings and NumPy arrays (numpy 1 `numpy.core` or 2 `numpy._core`, via
//! `_reconstruct` + `BUILD` or protocol 5's `_frombuffer`), pickle protocols 0-5, Python 2 or 3.
//! No code is run: any other class becomes an opaque object.
//!
//! Values live in an arena and containers hold indices, so the memo shares objects as Python
//! does and `DUP`/`GET` cost nothing; every opcode consumes input, so the arena is bounded by
//! the input's length.

mod numpy;
mod vm;

use super::npy::NdArray;

/// An index into [`Pickle`]'s arena.
pub type Id = usize;

/// One unpickled value.
#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    /// `None`.
    None,
    /// A bool.
    Bool(bool),
    /// An integer that fits in 64 bits.
    Int(i64),
    /// A float.
    Float(f64),
    /// A text string.
    Str(String),
    /// Bytes (also Python 2 `str`).
    Bytes(Vec<u8>),
    /// A list or set.
    List(Vec<Id>),
    /// A tuple.
    Tuple(Vec<Id>),
    /// A dict, in insertion order.
    Dict(Vec<(Id, Id)>),
    /// A NumPy array.
    Array(NdArray),
    /// A global name (`module`, `name`).
    Global(String, String),
    /// A NumPy dtype under construction: descriptor and byte order.
    Dtype(String, bool),
    /// An array awaiting its `BUILD` state.
    ArrayStub,
    /// Any other object.
    Object,
}

/// An unpickled value graph.
#[derive(Debug)]
pub struct Pickle {
    nodes: Vec<Node>,
    root: Id,
}

/// Most numbers decoded into arrays, in all (shared lists and memo references could
/// otherwise multiply a small input into a huge output).
pub(crate) const MAX_VALUES: usize = 1 << 23;

pub(crate) const NUMPY: [&str; 4] = [
    "numpy.core.multiarray",
    "numpy._core.multiarray",
    "numpy.core.numeric",
    "numpy._core.numeric",
];

impl Pickle {
    /// The top-level value.
    pub fn root(&self) -> Id {
        self.root
    }

    /// The value at `id`.
    pub fn node(&self, id: Id) -> &Node {
        self.nodes.get(id).unwrap_or(&Node::None)
    }

    /// The value under string key `key` of dict `dict`.
    pub fn get(&self, dict: Id, key: &str) -> Option<Id> {
        let Node::Dict(items) = self.node(dict) else {
            return None;
        };
        items
            .iter()
            .find(|(k, _)| self.text(*k) == Some(key))
            .map(|(_, v)| *v)
    }

    /// The string keys of dict `dict`.
    pub fn keys(&self, dict: Id) -> Vec<String> {
        let Node::Dict(items) = self.node(dict) else {
            return Vec::new();
        };
        items
            .iter()
            .filter_map(|(k, _)| self.text(*k).map(String::from))
            .collect()
    }

    /// A text or (Python 2) byte string as text.
    pub fn text(&self, id: Id) -> Option<&str> {
        match self.node(id) {
            Node::Str(s) => Some(s),
            Node::Bytes(b) => std::str::from_utf8(b).ok(),
            _ => None,
        }
    }

    /// A NumPy array, number, or nest of lists/tuples of numbers as an array; `None` for
    /// anything else (`None`, ragged lists, objects).
    pub fn array(&self, id: Id) -> Option<NdArray> {
        match self.node(id) {
            Node::Array(a) => Some(a.clone()),
            Node::Int(_) | Node::Float(_) | Node::Bool(_) => Some(NdArray {
                shape: vec![],
                data: vec![self.number(id)?],
            }),
            Node::List(_) | Node::Tuple(_) => {
                let mut shape = Vec::new();
                let mut data = Vec::new();
                self.flatten(id, 0, &mut shape, &mut data)?;
                Some(NdArray { shape, data })
            }
            _ => None,
        }
    }

    fn number(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Int(i) => Some(*i as f64),
            Node::Float(f) => Some(*f),
            Node::Bool(b) => Some(f64::from(u8::from(*b))),
            Node::Array(a) => a.scalar(),
            _ => None,
        }
    }

    fn flatten(
        &self,
        id: Id,
        depth: usize,
        shape: &mut Vec<usize>,
        out: &mut Vec<f64>,
    ) -> Option<()> {
        if depth > 8 {
            return None;
        }
        match self.node(id) {
            Node::List(items) | Node::Tuple(items) => {
                match shape.get(depth) {
                    None => shape.push(items.len()),
                    Some(&n) if n != items.len() => return None,
                    _ => {}
                }
                items
                    .iter()
                    .try_for_each(|&i| self.flatten(i, depth + 1, shape, out))
            }
            _ if depth == shape.len() && out.len() < MAX_VALUES => {
                out.push(self.number(id)?);
                Some(())
            }
            _ => None,
        }
    }

    /// Unpickles `bytes`.
    pub fn parse(bytes: &[u8]) -> Result<Pickle, String> {
        vm::Vm::new(bytes).run()
    }
}
