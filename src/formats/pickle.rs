//! A small, bounded reader for the Python pickles that hold keypoint annotations: dicts, lists,
//! tuples, numbers, strings and NumPy arrays (numpy 1 `numpy.core` or 2 `numpy._core`, via
//! `_reconstruct` + `BUILD` or protocol 5's `_frombuffer`), pickle protocols 0-5, Python 2 or 3.
//! No code is run: any other class becomes an opaque object.
//!
//! Values live in an arena and containers hold indices, so the memo shares objects as Python
//! does and `DUP`/`GET` cost nothing; every opcode consumes input, so the arena is bounded by
//! the input's length.

use std::collections::HashMap;

use super::npy::{Dtype, NdArray, array_from_raw};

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
const MAX_VALUES: usize = 1 << 23;

const NUMPY: [&str; 4] = [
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
        Vm {
            input: bytes,
            pos: 0,
            nodes: Vec::new(),
            stack: Vec::new(),
            marks: Vec::new(),
            memo: HashMap::new(),
            decoded: 0,
        }
        .run()
    }
}

struct Vm<'a> {
    input: &'a [u8],
    pos: usize,
    nodes: Vec<Node>,
    stack: Vec<Id>,
    marks: Vec<usize>,
    memo: HashMap<u64, Id>,
    /// Numbers decoded into arrays so far (bounded by [`MAX_VALUES`]).
    decoded: usize,
}

impl<'a> Vm<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.input.len())
            .ok_or("truncated pickle")?;
        let s = &self.input[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn uint(&mut self, n: usize) -> Result<u64, String> {
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(self.take(n)?);
        Ok(u64::from_le_bytes(b))
    }
    fn line(&mut self) -> Result<&'a str, String> {
        let rest = &self.input[self.pos..];
        let n = rest
            .iter()
            .position(|&c| c == b'\n')
            .ok_or("truncated pickle")?;
        let s = std::str::from_utf8(&rest[..n]).map_err(|_| "pickle text is not UTF-8")?;
        self.pos += n + 1;
        Ok(s.trim_end_matches('\r'))
    }
    fn push(&mut self, node: Node) {
        self.nodes.push(node);
        self.stack.push(self.nodes.len() - 1);
    }
    fn pop(&mut self) -> Result<Id, String> {
        self.stack
            .pop()
            .ok_or_else(|| "pickle stack underflow".into())
    }
    fn pop_mark(&mut self) -> Result<Vec<Id>, String> {
        let m = self.marks.pop().ok_or("pickle mark missing")?;
        if m > self.stack.len() {
            return Err("pickle mark missing".into());
        }
        Ok(self.stack.split_off(m))
    }
    fn top(&self) -> Result<Id, String> {
        self.stack
            .last()
            .copied()
            .ok_or_else(|| "pickle stack underflow".into())
    }
    fn sized_bytes(&mut self, width: usize) -> Result<&'a [u8], String> {
        let n = self.uint(width)?;
        self.take(usize::try_from(n).map_err(|_| "pickle length overflows")?)
    }
    fn text(&mut self, width: usize) -> Result<Node, String> {
        let b = self.sized_bytes(width)?;
        Ok(Node::Str(String::from_utf8_lossy(b).into_owned()))
    }
    fn extend(&mut self, target: Id, items: Vec<Id>) -> Result<(), String> {
        match self.nodes.get_mut(target) {
            Some(Node::List(v)) => v.extend(items),
            Some(Node::Object) => {}
            _ => return Err("pickle appends to a non-list".into()),
        }
        Ok(())
    }
    fn set_items(&mut self, target: Id, items: Vec<Id>) -> Result<(), String> {
        if !items.len().is_multiple_of(2) {
            return Err("pickle dict items are not pairs".into());
        }
        match self.nodes.get_mut(target) {
            Some(Node::Dict(d)) => d.extend(items.chunks(2).map(|p| (p[0], p[1]))),
            Some(Node::Object) => {}
            _ => return Err("pickle sets items on a non-dict".into()),
        }
        Ok(())
    }

    fn run(mut self) -> Result<Pickle, String> {
        loop {
            let op = *self.take(1)?.first().ok_or("truncated pickle")?;
            match op {
                0x80 => {
                    self.take(1)?;
                } // PROTO
                0x95 => {
                    self.take(8)?;
                } // FRAME
                b'.' => {
                    // STOP
                    let root = self.pop()?;
                    return Ok(Pickle {
                        nodes: self.nodes,
                        root,
                    });
                }
                b'(' => self.marks.push(self.stack.len()), // MARK
                b'0' => {
                    self.pop()?;
                } // POP
                b'1' => {
                    self.pop_mark()?;
                } // POP_MARK
                b'2' => {
                    let t = self.top()?;
                    self.stack.push(t);
                } // DUP
                b'N' => self.push(Node::None),
                0x88 => self.push(Node::Bool(true)),
                0x89 => self.push(Node::Bool(false)),
                b'J' => {
                    let v = self.uint(4)? as u32 as i32;
                    self.push(Node::Int(v.into()));
                }
                b'K' => {
                    let v = self.uint(1)?;
                    self.push(Node::Int(v as i64));
                }
                b'M' => {
                    let v = self.uint(2)?;
                    self.push(Node::Int(v as i64));
                }
                0x8a | 0x8b => {
                    // LONG1, LONG4
                    let b = self.sized_bytes(if op == 0x8a { 1 } else { 4 })?;
                    self.push(long(b));
                }
                b'G' => {
                    let b = self.take(8)?;
                    let v = f64::from_be_bytes(b.try_into().map_err(|_| "truncated pickle")?);
                    self.push(Node::Float(v));
                }
                b'I' | b'L' => {
                    // INT, LONG (text)
                    let s = self.line()?.trim_end_matches('L');
                    let node = match s {
                        "00" => Node::Bool(false),
                        "01" => Node::Bool(true),
                        _ => s
                            .parse::<i64>()
                            .map(Node::Int)
                            .or_else(|_| s.parse::<f64>().map(Node::Float))
                            .map_err(|_| format!("bad pickle integer {s:?}"))?,
                    };
                    self.push(node);
                }
                b'F' => {
                    let s = self.line()?;
                    let v = s
                        .parse::<f64>()
                        .map_err(|_| format!("bad pickle float {s:?}"))?;
                    self.push(Node::Float(v));
                }
                b'S' => {
                    let s = self.line()?;
                    self.push(Node::Bytes(unrepr(s)?));
                }
                b'V' => {
                    let s = self.line()?;
                    self.push(Node::Str(s.to_string()));
                }
                b'T' => {
                    let b = self.sized_bytes(4)?;
                    self.push(Node::Bytes(b.to_vec()));
                }
                b'U' => {
                    let b = self.sized_bytes(1)?;
                    self.push(Node::Bytes(b.to_vec()));
                }
                b'B' => {
                    let b = self.sized_bytes(4)?;
                    self.push(Node::Bytes(b.to_vec()));
                }
                b'C' => {
                    let b = self.sized_bytes(1)?;
                    self.push(Node::Bytes(b.to_vec()));
                }
                0x8e | 0x96 => {
                    let b = self.sized_bytes(8)?;
                    self.push(Node::Bytes(b.to_vec()));
                }
                b'X' => {
                    let n = self.text(4)?;
                    self.push(n);
                }
                0x8c => {
                    let n = self.text(1)?;
                    self.push(n);
                }
                0x8d => {
                    let n = self.text(8)?;
                    self.push(n);
                }
                b']' => self.push(Node::List(Vec::new())),
                0x8f => self.push(Node::List(Vec::new())), // EMPTY_SET
                b')' => self.push(Node::Tuple(Vec::new())),
                b'}' => self.push(Node::Dict(Vec::new())),
                b'l' | 0x91 => {
                    let v = self.pop_mark()?;
                    self.push(Node::List(v));
                } // LIST, FROZENSET
                b't' => {
                    let v = self.pop_mark()?;
                    self.push(Node::Tuple(v));
                }
                0x85..=0x87 => {
                    // TUPLE1-3
                    let n = (op - 0x84) as usize;
                    if self.stack.len() < n {
                        return Err("pickle stack underflow".into());
                    }
                    let v = self.stack.split_off(self.stack.len() - n);
                    self.push(Node::Tuple(v));
                }
                b'd' => {
                    let v = self.pop_mark()?;
                    self.nodes.push(Node::Dict(Vec::new()));
                    let d = self.nodes.len() - 1;
                    self.set_items(d, v)?;
                    self.stack.push(d);
                }
                b'a' => {
                    let v = self.pop()?;
                    let l = self.top()?;
                    self.extend(l, vec![v])?;
                }
                b'e' | 0x90 => {
                    let v = self.pop_mark()?;
                    let l = self.top()?;
                    self.extend(l, v)?;
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    let d = self.top()?;
                    self.set_items(d, vec![k, v])?;
                }
                b'u' => {
                    let v = self.pop_mark()?;
                    let d = self.top()?;
                    self.set_items(d, v)?;
                }
                b'c' => {
                    let module = self.line()?.to_string();
                    let name = self.line()?.to_string();
                    self.push(Node::Global(module, name));
                }
                0x93 => {
                    // STACK_GLOBAL
                    let name = self.pop()?;
                    let module = self.pop()?;
                    let s = |vm: &Self, id: Id| match vm.nodes.get(id) {
                        Some(Node::Str(s)) => Ok(s.clone()),
                        _ => Err("pickle STACK_GLOBAL needs strings".to_string()),
                    };
                    let node = Node::Global(s(&self, module)?, s(&self, name)?);
                    self.push(node);
                }
                b'R' => {
                    let args = self.pop()?;
                    let f = self.pop()?;
                    let node = self.reduce(f, args)?;
                    self.push(node);
                }
                0x81 => {
                    self.pop()?;
                    self.pop()?;
                    self.push(Node::Object);
                } // NEWOBJ
                0x92 => {
                    self.pop()?;
                    self.pop()?;
                    self.pop()?;
                    self.push(Node::Object);
                } // NEWOBJ_EX
                b'o' => {
                    self.pop_mark()?;
                    self.push(Node::Object);
                } // OBJ
                b'i' => {
                    self.line()?;
                    self.line()?;
                    self.pop_mark()?;
                    self.push(Node::Object);
                } // INST
                b'b' => {
                    let state = self.pop()?;
                    let obj = self.top()?;
                    self.build(obj, state)?;
                }
                b'p' => {
                    let s = self.line()?;
                    let k = s
                        .parse::<u64>()
                        .map_err(|_| format!("bad pickle memo key {s:?}"))?;
                    let t = self.top()?;
                    self.memo.insert(k, t);
                }
                b'q' => {
                    let k = self.uint(1)?;
                    let t = self.top()?;
                    self.memo.insert(k, t);
                }
                b'r' => {
                    let k = self.uint(4)?;
                    let t = self.top()?;
                    self.memo.insert(k, t);
                }
                0x94 => {
                    let k = self.memo.len() as u64;
                    let t = self.top()?;
                    self.memo.insert(k, t);
                }
                b'g' | b'h' | b'j' => {
                    let k = match op {
                        b'g' => {
                            let s = self.line()?;
                            s.parse::<u64>()
                                .map_err(|_| format!("bad pickle memo key {s:?}"))?
                        }
                        b'h' => self.uint(1)?,
                        _ => self.uint(4)?,
                    };
                    let id = *self
                        .memo
                        .get(&k)
                        .ok_or("pickle refers to a missing memo entry")?;
                    self.stack.push(id);
                }
                0x97 | 0x98 => return Err("pickle uses out-of-band buffers".into()),
                b'P' | b'Q' => return Err("pickle uses persistent ids".into()),
                0x82..=0x84 => return Err("pickle uses the extension registry".into()),
                other => return Err(format!("unknown pickle opcode 0x{other:02x}")),
            }
        }
    }

    /// The first few items of a tuple (all that reduce and build read).
    fn args(&self, id: Id) -> Vec<Id> {
        match self.nodes.get(id) {
            Some(Node::Tuple(v)) => v.iter().take(8).copied().collect(),
            _ => Vec::new(),
        }
    }

    fn array(
        &mut self,
        dt: Dtype,
        shape: Vec<usize>,
        fortran: bool,
        raw: &[u8],
    ) -> Result<Node, String> {
        let a = array_from_raw(dt, shape, fortran, raw)?;
        self.decoded += a.data.len();
        if self.decoded > MAX_VALUES {
            return Err("pickle decodes to too many numbers".into());
        }
        Ok(Node::Array(a))
    }

    fn global(&self, id: Id) -> Option<(&str, &str)> {
        match self.nodes.get(id)? {
            Node::Global(m, n) => Some((m.as_str(), n.as_str())),
            _ => None,
        }
    }

    fn dtype(&self, id: Id) -> Option<Dtype> {
        match self.nodes.get(id)? {
            Node::Dtype(descr, little) => {
                let mut d = Dtype::parse(descr).ok()?;
                if d.size > 1 {
                    d.little = *little;
                }
                Some(d)
            }
            _ => None,
        }
    }

    fn is_object_dtype(&self, id: Id) -> bool {
        matches!(self.nodes.get(id), Some(Node::Dtype(d, _)) if d.trim_start_matches(['<', '>', '|', '=']).starts_with('O'))
    }

    fn raw(&self, id: Id) -> Option<Vec<u8>> {
        match self.nodes.get(id)? {
            Node::Bytes(b) => Some(b.clone()),
            // Python 3 protocol <= 2 pickles bytes as latin-1 text (see `_codecs.encode`).
            Node::Str(s) => s.chars().map(|c| u8::try_from(u32::from(c)).ok()).collect(),
            _ => None,
        }
    }

    fn shape(&self, id: Id) -> Option<Vec<usize>> {
        match self.nodes.get(id)? {
            Node::Tuple(v) | Node::List(v) => v
                .iter()
                .map(|&i| match self.nodes.get(i) {
                    Some(Node::Int(n)) => usize::try_from(*n).ok(),
                    _ => None,
                })
                .collect(),
            Node::Int(n) => Some(vec![usize::try_from(*n).ok()?]),
            _ => None,
        }
    }

    fn reduce(&mut self, f: Id, args: Id) -> Result<Node, String> {
        let Some((module, name)) = self.global(f) else {
            return Ok(Node::Object);
        };
        let a = self.args(args);
        let is_numpy = NUMPY.contains(&module) || module == "numpy";
        Ok(match (is_numpy, name) {
            (true, "_reconstruct") => Node::ArrayStub,
            (true, "dtype") => match a.first().and_then(|&i| self.nodes.get(i)) {
                Some(Node::Str(d)) => Node::Dtype(d.clone(), true),
                Some(Node::Bytes(d)) => Node::Dtype(String::from_utf8_lossy(d).into_owned(), true),
                _ => Node::Object,
            },
            (true, "_frombuffer") if a.len() >= 3 => {
                let (Some(raw), Some(dt), Some(shape)) =
                    (self.raw(a[0]), self.dtype(a[1]), self.shape(a[2]))
                else {
                    return Err("malformed numpy array in pickle".into());
                };
                let fortran =
                    a.get(3).and_then(|&i| self.nodes.get(i)) == Some(&Node::Str("F".into()));
                self.array(dt, shape, fortran, &raw)?
            }
            (true, "scalar") if a.len() >= 2 => match (self.dtype(a[0]), self.raw(a[1])) {
                (Some(dt), Some(raw)) => self.array(dt, vec![], false, &raw)?,
                _ => Node::Object,
            },
            _ if module == "_codecs" && name == "encode" => {
                match a.first().and_then(|&i| self.raw(i)) {
                    Some(b) => {
                        self.decoded += b.len() / 8 + 1;
                        if self.decoded > MAX_VALUES {
                            return Err("pickle decodes to too many numbers".into());
                        }
                        Node::Bytes(b)
                    }
                    None => Node::Object,
                }
            }
            _ => Node::Object,
        })
    }

    fn build(&mut self, obj: Id, state: Id) -> Result<(), String> {
        let s = self.args(state);
        let built = match self.nodes.get(obj) {
            Some(Node::ArrayStub) if s.len() >= 5 && self.is_object_dtype(s[2]) => {
                // An object array's state holds its items: a 0-d one (`np.save` of a dict)
                // is its single item.
                match self.nodes.get(s[4]) {
                    Some(Node::List(items))
                        if items.len() == 1 && self.shape(s[1]).is_some_and(|d| d.is_empty()) =>
                    {
                        self.nodes[items[0]].clone()
                    }
                    Some(Node::List(items)) => Node::List(items.clone()),
                    _ => Node::Object,
                }
            }
            Some(Node::ArrayStub) if s.len() >= 5 => {
                let (Some(shape), Some(dt), Some(raw)) =
                    (self.shape(s[1]), self.dtype(s[2]), self.raw(s[4]))
                else {
                    return Err("malformed numpy array in pickle".into());
                };
                let fortran = matches!(
                    self.nodes.get(s[3]),
                    Some(Node::Bool(true)) | Some(Node::Int(1))
                );
                self.array(dt, shape, fortran, &raw)?
            }
            Some(Node::Dtype(descr, _)) if s.len() >= 2 => {
                let little = !matches!(self.nodes.get(s[1]), Some(Node::Str(e)) if e == ">");
                Node::Dtype(descr.clone(), little)
            }
            _ => return Ok(()),
        };
        self.nodes[obj] = built;
        Ok(())
    }
}

/// A little-endian two's-complement integer (LONG1/LONG4).
fn long(b: &[u8]) -> Node {
    if b.len() > 8 {
        return Node::Object;
    }
    let neg = b.last().is_some_and(|&x| x & 0x80 != 0);
    let mut buf = [if neg { 0xff } else { 0 }; 8];
    buf[..b.len()].copy_from_slice(b);
    Node::Int(i64::from_le_bytes(buf))
}

/// Decodes a protocol-0 `STRING` argument: a quoted Python literal with escapes.
fn unrepr(s: &str) -> Result<Vec<u8>, String> {
    let b = s.as_bytes();
    let q = *b.first().ok_or("bad pickle string")?;
    if b.len() < 2 || (q != b'\'' && q != b'"') || b[b.len() - 1] != q {
        return Err("bad pickle string".into());
    }
    let inner = &b[1..b.len() - 1];
    let mut out = Vec::with_capacity(inner.len());
    let mut i = 0;
    while i < inner.len() {
        if inner[i] != b'\\' {
            out.push(inner[i]);
            i += 1;
            continue;
        }
        let c = *inner.get(i + 1).ok_or("bad pickle string")?;
        i += 2;
        match c {
            b'n' => out.push(b'\n'),
            b't' => out.push(b'\t'),
            b'r' => out.push(b'\r'),
            b'0'..=b'7' => {
                let mut v = u32::from(c - b'0');
                for _ in 0..2 {
                    match inner.get(i) {
                        Some(d @ b'0'..=b'7') => {
                            v = v * 8 + u32::from(d - b'0');
                            i += 1;
                        }
                        _ => break,
                    }
                }
                out.push(v as u8);
            }
            b'x' => {
                let h = inner
                    .get(i..i + 2)
                    .and_then(|h| std::str::from_utf8(h).ok())
                    .ok_or("bad pickle string")?;
                out.push(u8::from_str_radix(h, 16).map_err(|_| "bad pickle string")?);
                i += 2;
            }
            other => out.push(other),
        }
    }
    Ok(out)
}
