//! The header of a NumPy `.npy` file (magic, version, a Python-literal dict with `descr`,
//! `fortran_order` and `shape`), parsed without trusting it: used to tell a pickled object
//! array (`|O`, idtracker.ai's `trajectories.npy`) from a plain float array, and to find where
//! the payload starts.

/// The parsed header of a `.npy` file.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct NpyHeader {
    /// The dtype descriptor, e.g. `<f8` or `|O`.
    pub descr: String,
    /// Whether the data are stored column-major.
    pub fortran_order: bool,
    /// The array's shape.
    pub shape: Vec<usize>,
    /// Byte offset of the data (or the pickle) after the header.
    pub data_offset: usize,
}

impl NpyHeader {
    /// Parses the header at the start of `bytes`; the error says what is wrong.
    pub fn parse(bytes: &[u8]) -> Result<NpyHeader, String> {
        if !bytes.starts_with(b"\x93NUMPY") {
            return Err("no NumPy magic `\\x93NUMPY` at the start".into());
        }
        let major = *bytes.get(6).ok_or("truncated header")?;
        let (len, start): (usize, usize) = match major {
            1 => {
                let b = bytes.get(8..10).ok_or("truncated header")?;
                (u16::from_le_bytes([b[0], b[1]]) as usize, 10)
            }
            2 | 3 => {
                let b = bytes.get(8..12).ok_or("truncated header")?;
                (u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize, 12)
            }
            v => return Err(format!("unsupported .npy version {v}")),
        };
        let end = start.checked_add(len).ok_or("header length overflows")?;
        let text = bytes.get(start..end).ok_or("header longer than the file")?;
        let text = std::str::from_utf8(text).map_err(|_| "header is not text")?;
        let descr = quoted_value(text, "descr").ok_or("header has no `descr`")?;
        let fortran_order = match after_key(text, "fortran_order") {
            Some(rest) if rest.starts_with("True") => true,
            Some(rest) if rest.starts_with("False") => false,
            _ => return Err("header has no `fortran_order`".into()),
        };
        let shape_text = after_key(text, "shape").ok_or("header has no `shape`")?;
        let inner = shape_text
            .strip_prefix('(')
            .and_then(|s| s.split(')').next())
            .ok_or("`shape` is not a tuple")?;
        let shape = inner
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.trim_end_matches('L')
                    .parse::<usize>()
                    .map_err(|_| format!("bad shape entry `{s}`"))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(NpyHeader { descr, fortran_order, shape, data_offset: end })
    }
}

/// The text after `'key':` (whitespace skipped).
fn after_key<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    let at = text.find(&format!("'{key}'")).or_else(|| text.find(&format!("\"{key}\"")))?;
    let rest = &text[at + key.len() + 2..];
    Some(rest.trim_start().strip_prefix(':')?.trim_start())
}

/// The quoted string value of `key`.
fn quoted_value(text: &str, key: &str) -> Option<String> {
    let rest = after_key(text, key)?;
    let quote = rest.chars().next().filter(|c| *c == '\'' || *c == '"')?;
    let body = &rest[1..];
    Some(body[..body.find(quote)?].to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(header: &str) -> Vec<u8> {
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        b
    }

    #[test]
    fn parses_plain_and_object_headers() {
        let text = "{'descr': '<f8', 'fortran_order': False, 'shape': (300, 100, 2), }\n";
        let h = NpyHeader::parse(&npy(text)).unwrap();
        assert_eq!(h.descr, "<f8");
        assert!(!h.fortran_order);
        assert_eq!(h.shape, vec![300, 100, 2]);
        assert_eq!(h.data_offset, 10 + text.len());
        let h = NpyHeader::parse(&npy("{'descr': '|O', 'fortran_order': True, 'shape': (), }"))
            .unwrap();
        assert_eq!((h.descr.as_str(), h.fortran_order, h.shape.len()), ("|O", true, 0));
    }

    #[test]
    fn refuses_non_npy() {
        assert!(NpyHeader::parse(b"frame,x,y\n").is_err());
        assert!(NpyHeader::parse(b"\x93NUMPY\x01\x00\xff\x00{").is_err());
    }
}
