//! The pickle machine: opcodes of protocols 0-5 over an arena of [`Node`]s.

use std::collections::HashMap;

use super::{Id, Node, Pickle};

/// The machine's state while unpickling.
pub(super) struct Vm<'a> {
    pub(super) input: &'a [u8],
    pub(super) pos: usize,
    pub(super) nodes: Vec<Node>,
    pub(super) stack: Vec<Id>,
    pub(super) marks: Vec<usize>,
    pub(super) memo: HashMap<u64, Id>,
    /// Numbers decoded into arrays so far (bounded by [`super::MAX_VALUES`]).
    pub(super) decoded: usize,
}

impl<'a> Vm<'a> {
    /// A machine at the start of `input`.
    pub(super) fn new(input: &'a [u8]) -> Vm<'a> {
        Vm {
            input,
            pos: 0,
            nodes: Vec::new(),
            stack: Vec::new(),
            marks: Vec::new(),
            memo: HashMap::new(),
            decoded: 0,
        }
    }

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

    /// Runs to `STOP`.
    pub(super) fn run(mut self) -> Result<Pickle, String> {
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
