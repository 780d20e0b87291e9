//! A safe reader of Python pickles, enough for idtracker.ai's `trajectories.npy` (a pickled dict
//! of NumPy arrays, protocols 2 to 5).
//!
//! Nothing is executed: `GLOBAL` only records a module and a name, and `REDUCE` / `BUILD` /
//! `NEWOBJ` only record "this callable with these arguments, then this state". The NumPy
//! structures are then recognised by the names they were pickled with
//! (`numpy.core.multiarray._reconstruct`, `numpy.dtype`, `numpy.core.multiarray.scalar`,
//! `_codecs.encode`) and rebuilt from their raw bytes. Objects live in an arena addressed by
//! index, so memo references and later in-place changes (`APPENDS`, `SETITEMS`, `BUILD`) see one
//! shared object, as in Python.

/// Index of an object in [`Pickle`]'s arena.
pub(super) type ObjectId = usize;

/// One unpickled object.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Object {
    /// `None`.
    None,
    /// A bool.
    Bool(bool),
    /// An int that fits in i64.
    Int(i64),
    /// An int too large for i64 (kept only as a float approximation).
    BigInt(f64),
    /// A float.
    Float(f64),
    /// A text string.
    Str(String),
    /// Bytes (also Python 2 `str`, which NumPy used for raw array data).
    Bytes(Vec<u8>),
    /// A list.
    List(Vec<ObjectId>),
    /// A tuple.
    Tuple(Vec<ObjectId>),
    /// A dict, in insertion order.
    Dict(Vec<(ObjectId, ObjectId)>),
    /// A set or frozenset.
    Set(Vec<ObjectId>),
    /// A reference to `module.name`, never resolved.
    Global { module: String, name: String },
    /// `callable(*args)` as recorded by REDUCE or NEWOBJ, with the state a BUILD gave it.
    Call { callable: ObjectId, args: ObjectId, state: Option<ObjectId> },
}

/// A parsed pickle: its objects and the one STOP returned.
#[derive(Debug)]
pub(super) struct Pickle {
    objects: Vec<Object>,
    root: ObjectId,
}

/// A NumPy dtype rebuilt from its pickle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct DType {
    /// Kind character: `f` float, `i` signed int, `u` unsigned, `b` bool, `O` object...
    pub kind: char,
    /// Bytes per element.
    pub size: usize,
    /// Whether multi-byte elements are big-endian.
    pub big_endian: bool,
}

/// A NumPy array rebuilt from its pickle.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct NdArray {
    /// Shape.
    pub shape: Vec<usize>,
    /// Element type.
    pub dtype: DType,
    /// Whether the data are column-major.
    pub fortran_order: bool,
    /// Raw element bytes (numeric dtypes).
    pub bytes: Vec<u8>,
    /// Elements of an object array.
    pub items: Vec<ObjectId>,
}

impl NdArray {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// The elements of a float or integer array as f64, in C (row-major) order.
    pub fn to_f64(&self) -> Result<Vec<f64>, String> {
        let n = self.len();
        let size = self.dtype.size;
        if size == 0 || self.bytes.len() != n * size {
            return Err(format!(
                "array data hold {} bytes, expected {n} elements of {size} bytes",
                self.bytes.len()
            ));
        }
        let big = self.dtype.big_endian;
        let decode = |chunk: &[u8]| -> Option<f64> {
            let mut b = [0u8; 8];
            b[..size].copy_from_slice(chunk);
            if big {
                b[..size].reverse();
            }
            Some(match (self.dtype.kind, size) {
                ('f', 8) => f64::from_le_bytes(b),
                ('f', 4) => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                ('i', 8) => i64::from_le_bytes(b) as f64,
                ('i', 4) => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                ('u', 8) => u64::from_le_bytes(b) as f64,
                ('u', 4) => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                _ => return None,
            })
        };
        let values: Vec<f64> =
            self.bytes.chunks_exact(size).map(decode).collect::<Option<_>>().ok_or_else(|| {
                format!("dtype {}{} is not a supported number type", self.dtype.kind, size)
            })?;
        if !self.fortran_order || self.shape.len() < 2 {
            return Ok(values);
        }
        // Column-major storage: element (i0, i1, ...) sits at sum(i_k * prod(shape[..k])).
        let mut c_order = Vec::with_capacity(n);
        let mut index = vec![0usize; self.shape.len()];
        for _ in 0..n {
            let mut at = 0;
            let mut stride = 1;
            for (k, &i) in index.iter().enumerate() {
                at += i * stride;
                stride *= self.shape[k];
            }
            c_order.push(values[at]);
            for k in (0..index.len()).rev() {
                index[k] += 1;
                if index[k] < self.shape[k] {
                    break;
                }
                index[k] = 0;
            }
        }
        Ok(c_order)
    }
}

impl Pickle {
    /// Parses a pickle, executing nothing; the error names the byte offset of the fault.
    pub fn parse(bytes: &[u8]) -> Result<Pickle, String> {
        Machine {
            input: bytes,
            pos: 0,
            objects: Vec::new(),
            stack: Vec::new(),
            marks: Vec::new(),
            memo: Default::default(),
        }
        .run()
    }

    /// The object the pickle returned.
    pub fn root(&self) -> ObjectId {
        self.root
    }

    /// The object at `id`.
    pub fn object(&self, id: ObjectId) -> &Object {
        &self.objects[id]
    }

    /// Text of a string (or Latin-1 bytes, as Python 2 pickles hold).
    pub fn text(&self, id: ObjectId) -> Option<String> {
        match self.object(id) {
            Object::Str(s) => Some(s.clone()),
            Object::Bytes(b) => Some(b.iter().map(|&c| c as char).collect()),
            _ => None,
        }
    }

    /// The value of `key` in the dict `dict`.
    pub fn dict_get(&self, dict: ObjectId, key: &str) -> Option<ObjectId> {
        match self.object(dict) {
            Object::Dict(pairs) => {
                pairs.iter().find(|(k, _)| self.text(*k).as_deref() == Some(key)).map(|(_, v)| *v)
            }
            _ => None,
        }
    }

    /// A number: an int, a float, or a NumPy scalar (`numpy.core.multiarray.scalar(dtype, bytes)`).
    pub fn number(&self, id: ObjectId) -> Option<f64> {
        match self.object(id) {
            Object::Int(v) => Some(*v as f64),
            Object::BigInt(v) | Object::Float(v) => Some(*v),
            Object::Bool(b) => Some(f64::from(u8::from(*b))),
            Object::Call { callable, args, .. }
                if self.is_global(*callable, "multiarray", "scalar") =>
            {
                let args = self.tuple(*args)?;
                let dtype = self.dtype(*args.first()?).ok()?;
                let bytes = self.byte_string(*args.get(1)?)?;
                let array =
                    NdArray { shape: vec![], dtype, fortran_order: false, bytes, items: vec![] };
                array.to_f64().ok()?.first().copied()
            }
            _ => None,
        }
    }

    /// Rebuilds the NumPy array pickled at `id` (`_reconstruct` + BUILD state).
    pub fn ndarray(&self, id: ObjectId) -> Result<NdArray, String> {
        let Object::Call { callable, state, .. } = self.object(id) else {
            return Err(format!("expected a NumPy array, found {}", self.describe(id)));
        };
        if !self.is_global(*callable, "multiarray", "_reconstruct") {
            return Err(format!("expected a NumPy array, found {}", self.describe(id)));
        }
        let state = state.ok_or("NumPy array without state")?;
        let fields = self.tuple(state).ok_or("NumPy array state is not a tuple")?;
        // State: (version, shape, dtype, is_fortran, data); version 1 only.
        let [_, shape, dtype, fortran, data] = fields[..] else {
            return Err(format!("NumPy array state has {} fields, expected 5", fields.len()));
        };
        let shape = self
            .tuple(shape)
            .ok_or("NumPy array shape is not a tuple")?
            .iter()
            .map(|&d| match self.object(d) {
                Object::Int(v) => {
                    usize::try_from(*v).map_err(|_| format!("negative dimension {v}"))
                }
                _ => Err("NumPy array dimension is not an int".to_string()),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let dtype = self.dtype(dtype)?;
        let fortran_order = matches!(self.object(fortran), Object::Bool(true) | Object::Int(1));
        let (bytes, items) = if dtype.kind == 'O' {
            match self.object(data) {
                Object::List(items) => (Vec::new(), items.clone()),
                _ => return Err("object array data is not a list".into()),
            }
        } else {
            (self.byte_string(data).ok_or("NumPy array data are not bytes")?, Vec::new())
        };
        Ok(NdArray { shape, dtype, fortran_order, bytes, items })
    }

    /// Rebuilds a dtype pickled as `numpy.dtype('f8', False, True)` + BUILD `(3, '<', ...)`.
    fn dtype(&self, id: ObjectId) -> Result<DType, String> {
        let Object::Call { callable, args, state } = self.object(id) else {
            return Err(format!("expected a NumPy dtype, found {}", self.describe(id)));
        };
        if !self.is_global(*callable, "numpy", "dtype") {
            return Err(format!("expected a NumPy dtype, found {}", self.describe(id)));
        }
        let args = self.tuple(*args).ok_or("dtype arguments are not a tuple")?;
        let code = args.first().and_then(|&a| self.text(a)).ok_or("dtype without a type code")?;
        let mut chars = code.chars();
        let kind = chars.next().ok_or("empty dtype code")?;
        let size = if kind == 'O' {
            8
        } else {
            chars.as_str().parse::<usize>().map_err(|_| format!("unsupported dtype `{code}`"))?
        };
        let order = state
            .and_then(|s| self.tuple(s))
            .and_then(|fields| fields.get(1).and_then(|&o| self.text(o)));
        let big_endian = order.as_deref() == Some(">");
        Ok(DType { kind, size, big_endian })
    }

    /// Bytes, also when pickled as `_codecs.encode(text, 'latin1')` (protocol 2).
    fn byte_string(&self, id: ObjectId) -> Option<Vec<u8>> {
        match self.object(id) {
            Object::Bytes(b) => Some(b.clone()),
            Object::Call { callable, args, .. }
                if self.is_global(*callable, "_codecs", "encode") =>
            {
                let args = self.tuple(*args)?;
                let Object::Str(text) = self.object(*args.first()?) else { return None };
                text.chars().map(|c| u8::try_from(u32::from(c)).ok()).collect()
            }
            _ => None,
        }
    }

    fn tuple(&self, id: ObjectId) -> Option<&[ObjectId]> {
        match self.object(id) {
            Object::Tuple(items) | Object::List(items) => Some(items),
            _ => None,
        }
    }

    /// Whether `id` is the global `name` of a module ending in `module_suffix`
    /// (`numpy.core.multiarray` and NumPy 2's `numpy._core.multiarray` alike).
    fn is_global(&self, id: ObjectId, module_suffix: &str, name: &str) -> bool {
        matches!(self.object(id), Object::Global { module, name: n } if n == name && module.ends_with(module_suffix))
    }

    /// A short description for messages.
    fn describe(&self, id: ObjectId) -> String {
        match self.object(id) {
            Object::Call { callable, .. } => match self.object(*callable) {
                Object::Global { module, name } => format!("an object built by {module}.{name}"),
                _ => "an object".into(),
            },
            Object::Dict(_) => "a dict".into(),
            Object::List(_) => "a list".into(),
            Object::Tuple(_) => "a tuple".into(),
            other => format!("{other:?}").chars().take(40).collect(),
        }
    }
}

/// The pickle virtual machine: a stack of object ids, marks and a memo.
struct Machine<'a> {
    input: &'a [u8],
    pos: usize,
    objects: Vec<Object>,
    stack: Vec<ObjectId>,
    marks: Vec<usize>,
    memo: std::collections::HashMap<u64, ObjectId>,
}

impl Machine<'_> {
    fn run(mut self) -> Result<Pickle, String> {
        loop {
            let at = self.pos;
            let op = self.take(1)?[0];
            self.step(op).map_err(|e| format!("pickle byte {at} (opcode 0x{op:02x}): {e}"))?;
            if op == b'.' {
                let root = self.pop()?;
                return Ok(Pickle { objects: self.objects, root });
            }
        }
    }

    fn step(&mut self, op: u8) -> Result<(), String> {
        match op {
            b'.' => {}
            0x80 => {
                self.take(1)?;
            }
            0x95 => {
                self.take(8)?;
            }
            b'(' => self.marks.push(self.stack.len()),
            b'0' => {
                self.pop()?;
            }
            b'1' => {
                self.pop_mark()?;
            }
            b'2' => {
                let top = *self.stack.last().ok_or("stack underflow")?;
                self.stack.push(top);
            }
            b'N' => self.push(Object::None),
            0x88 => self.push(Object::Bool(true)),
            0x89 => self.push(Object::Bool(false)),
            b'J' => {
                let v = i32::from_le_bytes(self.array::<4>()?);
                self.push(Object::Int(i64::from(v)));
            }
            b'K' => {
                let v = self.take(1)?[0];
                self.push(Object::Int(i64::from(v)));
            }
            b'M' => {
                let v = u16::from_le_bytes(self.array::<2>()?);
                self.push(Object::Int(i64::from(v)));
            }
            0x8a | 0x8b => {
                let n = if op == 0x8a { self.take(1)?[0] as usize } else { self.length(4)? };
                let value = long_from_le(self.take(n)?);
                self.push(value);
            }
            b'I' | b'L' => {
                let line = self.line()?;
                let text = line.trim_end_matches('L');
                let object = match text {
                    "00" => Object::Bool(false),
                    "01" => Object::Bool(true),
                    _ => text
                        .parse::<i64>()
                        .map(Object::Int)
                        .or_else(|_| text.parse::<f64>().map(Object::BigInt))
                        .map_err(|_| format!("bad int `{text}`"))?,
                };
                self.push(object);
            }
            b'G' => {
                let v = f64::from_be_bytes(self.array::<8>()?);
                self.push(Object::Float(v));
            }
            b'F' => {
                let line = self.line()?;
                let v = line.trim().parse::<f64>().map_err(|_| format!("bad float `{line}`"))?;
                self.push(Object::Float(v));
            }
            0x8c | b'X' | 0x8d => {
                let n = match op {
                    0x8c => self.take(1)?[0] as usize,
                    b'X' => self.length(4)?,
                    _ => self.length(8)?,
                };
                let text = std::str::from_utf8(self.take(n)?)
                    .map_err(|_| "string is not UTF-8")?
                    .to_owned();
                self.push(Object::Str(text));
            }
            b'V' => {
                let line = self.line()?;
                self.push(Object::Str(line));
            }
            b'C' | b'B' | 0x8e | 0x96 | b'U' | b'T' => {
                let n = match op {
                    b'C' | b'U' => self.take(1)?[0] as usize,
                    b'B' | b'T' => self.length(4)?,
                    _ => self.length(8)?,
                };
                let bytes = self.take(n)?.to_vec();
                self.push(Object::Bytes(bytes));
            }
            b'}' => self.push(Object::Dict(Vec::new())),
            b']' => self.push(Object::List(Vec::new())),
            b')' => self.push(Object::Tuple(Vec::new())),
            0x8f => self.push(Object::Set(Vec::new())),
            b'd' => {
                let items = self.pop_mark()?;
                let pairs = pairs(&items)?;
                self.push(Object::Dict(pairs));
            }
            b'l' => {
                let items = self.pop_mark()?;
                self.push(Object::List(items));
            }
            b't' => {
                let items = self.pop_mark()?;
                self.push(Object::Tuple(items));
            }
            0x91 => {
                let items = self.pop_mark()?;
                self.push(Object::Set(items));
            }
            0x85..=0x87 => {
                let n = (op - 0x84) as usize;
                if self.stack.len() < n {
                    return Err("stack underflow".into());
                }
                let items = self.stack.split_off(self.stack.len() - n);
                self.push(Object::Tuple(items));
            }
            b'a' => {
                let item = self.pop()?;
                let list = *self.stack.last().ok_or("stack underflow")?;
                self.extend_list(list, vec![item])?;
            }
            b'e' | 0x90 => {
                let items = self.pop_mark()?;
                let list = *self.stack.last().ok_or("stack underflow")?;
                self.extend_list(list, items)?;
            }
            b's' => {
                let value = self.pop()?;
                let key = self.pop()?;
                let dict = *self.stack.last().ok_or("stack underflow")?;
                self.extend_dict(dict, vec![(key, value)])?;
            }
            b'u' => {
                let items = self.pop_mark()?;
                let dict = *self.stack.last().ok_or("stack underflow")?;
                self.extend_dict(dict, pairs(&items)?)?;
            }
            b'c' => {
                let module = self.line()?;
                let name = self.line()?;
                self.push(Object::Global { module, name });
            }
            0x93 => {
                let name = self.pop()?;
                let module = self.pop()?;
                match (&self.objects[module], &self.objects[name]) {
                    (Object::Str(m), Object::Str(n)) => {
                        let global = Object::Global { module: m.clone(), name: n.clone() };
                        self.push(global);
                    }
                    _ => return Err("STACK_GLOBAL needs two strings".into()),
                }
            }
            b'R' | 0x81 => {
                let args = self.pop()?;
                let callable = self.pop()?;
                self.push(Object::Call { callable, args, state: None });
            }
            0x92 => {
                let _kwargs = self.pop()?;
                let args = self.pop()?;
                let callable = self.pop()?;
                self.push(Object::Call { callable, args, state: None });
            }
            b'b' => {
                let new_state = self.pop()?;
                let target = *self.stack.last().ok_or("stack underflow")?;
                match &mut self.objects[target] {
                    Object::Call { state, .. } => *state = Some(new_state),
                    _ => return Err("BUILD on an object that was not constructed".into()),
                }
            }
            b'p' => {
                let key = self.line()?.parse::<u64>().map_err(|_| "bad PUT index")?;
                self.memoize(key)?;
            }
            b'q' => {
                let key = u64::from(self.take(1)?[0]);
                self.memoize(key)?;
            }
            b'r' => {
                let key = u64::from(u32::from_le_bytes(self.array::<4>()?));
                self.memoize(key)?;
            }
            0x94 => {
                let key = self.memo.len() as u64;
                self.memoize(key)?;
            }
            b'g' | b'h' | b'j' => {
                let key = match op {
                    b'g' => self.line()?.parse::<u64>().map_err(|_| "bad GET index")?,
                    b'h' => u64::from(self.take(1)?[0]),
                    _ => u64::from(u32::from_le_bytes(self.array::<4>()?)),
                };
                let id = *self.memo.get(&key).ok_or_else(|| format!("memo {key} is unset"))?;
                self.stack.push(id);
            }
            other => {
                return Err(format!(
                    "unsupported opcode `{}` (only plain data and NumPy arrays are read)",
                    other.escape_ascii()
                ))
            }
        }
        Ok(())
    }

    fn push(&mut self, object: Object) {
        self.objects.push(object);
        self.stack.push(self.objects.len() - 1);
    }

    fn pop(&mut self) -> Result<ObjectId, String> {
        if self.marks.last().is_some_and(|&m| m >= self.stack.len()) {
            return Err("pop across a mark".into());
        }
        self.stack.pop().ok_or_else(|| "stack underflow".into())
    }

    fn pop_mark(&mut self) -> Result<Vec<ObjectId>, String> {
        let mark = self.marks.pop().ok_or("no mark on the stack")?;
        if mark > self.stack.len() {
            return Err("mark above the stack".into());
        }
        Ok(self.stack.split_off(mark))
    }

    fn memoize(&mut self, key: u64) -> Result<(), String> {
        let top = *self.stack.last().ok_or("stack underflow")?;
        self.memo.insert(key, top);
        Ok(())
    }

    fn extend_list(&mut self, list: ObjectId, items: Vec<ObjectId>) -> Result<(), String> {
        match &mut self.objects[list] {
            Object::List(v) | Object::Set(v) => {
                v.extend(items);
                Ok(())
            }
            _ => Err("APPEND to something that is not a list".into()),
        }
    }

    fn extend_dict(
        &mut self,
        dict: ObjectId,
        new: Vec<(ObjectId, ObjectId)>,
    ) -> Result<(), String> {
        match &mut self.objects[dict] {
            Object::Dict(v) => {
                v.extend(new);
                Ok(())
            }
            _ => Err("SETITEM on something that is not a dict".into()),
        }
    }

    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end =
            self.pos.checked_add(n).filter(|&e| e <= self.input.len()).ok_or("truncated pickle")?;
        let bytes = &self.input[self.pos..end];
        self.pos = end;
        Ok(bytes)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    /// A little-endian length of `width` bytes, which cannot exceed what is left of the input.
    fn length(&mut self, width: usize) -> Result<usize, String> {
        let mut b = [0u8; 8];
        b[..width].copy_from_slice(self.take(width)?);
        usize::try_from(u64::from_le_bytes(b)).map_err(|_| "length too large".to_string())
    }

    fn line(&mut self) -> Result<String, String> {
        let rest = &self.input[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').ok_or("unterminated line")?;
        let text = std::str::from_utf8(&rest[..end]).map_err(|_| "line is not UTF-8")?.to_owned();
        self.pos += end + 1;
        Ok(text)
    }
}

/// Key-value pairs from a flat list of alternating keys and values.
fn pairs(items: &[ObjectId]) -> Result<Vec<(ObjectId, ObjectId)>, String> {
    if items.len() % 2 != 0 {
        return Err("odd number of dict items".into());
    }
    Ok(items.chunks(2).map(|kv| (kv[0], kv[1])).collect())
}

/// A little-endian two's-complement integer of any length.
fn long_from_le(bytes: &[u8]) -> Object {
    if bytes.is_empty() {
        return Object::Int(0);
    }
    let negative = bytes[bytes.len() - 1] & 0x80 != 0;
    if bytes.len() <= 8 {
        let mut b = [if negative { 0xff } else { 0 }; 8];
        b[..bytes.len()].copy_from_slice(bytes);
        return Object::Int(i64::from_le_bytes(b));
    }
    let magnitude = bytes.iter().rev().fold(0.0, |acc, &b| acc * 256.0 + f64::from(b));
    let value = if negative { magnitude - 2f64.powi(8 * bytes.len() as i32) } else { magnitude };
    Object::BigInt(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `pickle.dumps({'a': 1, 'b': [2.5, 'x']}, protocol=2)`, written out by hand.
    const DICT_P2: &[u8] = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01K\x01X\x01\x00\x00\x00bq\x02]q\x03(G@\x04\x00\x00\x00\x00\x00\x00X\x01\x00\x00\x00xq\x04eu.";

    #[test]
    fn parses_a_plain_dict() {
        let p = Pickle::parse(DICT_P2).unwrap();
        let a = p.dict_get(p.root(), "a").unwrap();
        assert_eq!(p.number(a), Some(1.0));
        let b = p.dict_get(p.root(), "b").unwrap();
        let Object::List(items) = p.object(b) else { panic!("not a list") };
        assert_eq!(p.number(items[0]), Some(2.5));
        assert_eq!(p.text(items[1]).as_deref(), Some("x"));
    }

    /// Builds, with protocol-4 opcodes, the pickle NumPy writes for a float64 array of `shape`
    /// holding `values` (little-endian), memoising the dtype as NumPy does.
    fn numpy_array_pickle(shape: &[u8], values: &[f64]) -> Vec<u8> {
        let mut p = b"\x80\x04".to_vec();
        p.extend(b"\x8c\x15numpy.core.multiarray\x94\x8c\x0c_reconstruct\x94\x93\x94");
        p.extend(
            b"\x8c\x05numpy\x94\x8c\x07ndarray\x94\x93\x94K\x00\x85\x94C\x01b\x94\x87\x94R\x94",
        );
        p.extend(b"(K\x01");
        for &d in shape {
            p.extend([b'K', d]);
        }
        p.extend(match shape.len() {
            1 => b"\x85".to_vec(),
            2 => b"\x86".to_vec(),
            _ => b"\x87".to_vec(),
        });
        p.extend(b"\x8c\x05numpy\x94\x8c\x05dtype\x94\x93\x94\x8c\x02f8\x94\x89\x88\x87\x94R\x94");
        p.extend(b"(K\x03\x8c\x01<\x94NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94b");
        p.push(0x89);
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        p.push(b'B');
        p.extend((bytes.len() as u32).to_le_bytes());
        p.extend(bytes);
        p.extend(b"\x94t\x94b.");
        p
    }

    #[test]
    fn rebuilds_a_numpy_float_array() {
        let pickle = numpy_array_pickle(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, f64::NAN]);
        let p = Pickle::parse(&pickle).unwrap();
        let a = p.ndarray(p.root()).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.dtype, DType { kind: 'f', size: 8, big_endian: false });
        let v = a.to_f64().unwrap();
        assert_eq!(v[..5], [1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!(v[5].is_nan());
    }

    #[test]
    fn fortran_order_is_transposed_to_c_order() {
        let a = NdArray {
            shape: vec![2, 3],
            dtype: DType { kind: 'f', size: 8, big_endian: false },
            fortran_order: true,
            // Column-major storage of [[1, 2, 3], [4, 5, 6]].
            bytes: [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0].iter().flat_map(|v| v.to_le_bytes()).collect(),
            items: vec![],
        };
        assert_eq!(a.to_f64().unwrap(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn code_running_opcodes_are_refused() {
        // `cos\nsystem\n(S'echo'\ntR.`: INST/STRING opcodes of protocol 0.
        let e = Pickle::parse(b"cos\nsystem\n(S'echo hi'\ntR.").unwrap_err();
        assert!(e.contains("unsupported opcode"), "{e}");
        // Even when it parses, a REDUCE is only recorded, never called.
        let p = Pickle::parse(b"\x80\x02cos\nsystem\nX\x02\x00\x00\x00hi\x85R.").unwrap();
        assert!(matches!(p.object(p.root()), Object::Call { .. }));
        assert!(p.ndarray(p.root()).is_err());
    }

    #[test]
    fn truncated_input_is_an_error_not_a_panic() {
        let full = numpy_array_pickle(&[1, 2], &[1.0, 2.0]);
        for cut in 0..full.len() {
            assert!(Pickle::parse(&full[..cut]).is_err(), "cut at {cut}");
        }
    }
}
