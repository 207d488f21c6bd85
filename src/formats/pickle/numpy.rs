//! What `REDUCE` and `BUILD` make of NumPy's globals (arrays, dtypes, scalars) and of
//! Python 3's latin-1 byte strings; every other class stays an opaque object.

use super::vm::Vm;
use super::{Id, MAX_VALUES, NUMPY, Node};
use crate::formats::npy::{Dtype, array_from_raw};

impl Vm<'_> {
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

    /// `REDUCE`: calls global `f` on `args`, as far as NumPy and byte strings need.
    pub(super) fn reduce(&mut self, f: Id, args: Id) -> Result<Node, String> {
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

    /// `BUILD`: fills an array or dtype from its state.
    pub(super) fn build(&mut self, obj: Id, state: Id) -> Result<(), String> {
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
