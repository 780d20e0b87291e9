//! A corpus of broken and unusual tracker files, generated at test time from the real files of
//! `../shared/data` (never committed: their licences are the data owners'), imported by the
//! binary. Every case either fails with a data error that names the file, or gives an output
//! identical to that of the unmodified file; none panics, none leaves a partial output or a
//! temporary file, and no import peaks above 200 MB of resident memory.

use crate::common;

use std::path::{Path, PathBuf};

use ndarray::{Array, Array3, IxDyn};
use ndarray_npy::{NpzReader, ReadNpyExt, WriteNpyExt};

/// What a case must give.
#[derive(Debug, Clone)]
enum Expect {
    /// Exit code 1 and a message naming this (the file, or the folder of a per-individual set).
    Error(String),
    /// Exit code 0 and the output of the unmodified files, byte for byte.
    Same,
}

/// The unmodified files of one format, how to import them, and which of them cases modify.
struct Base {
    key: &'static str,
    /// The files given to `shoal import`, from `../shared/data`.
    files: Vec<PathBuf>,
    /// Files copied beside them but not given (idtracker.ai's attributes.json).
    extras: Vec<PathBuf>,
    flags: Vec<&'static str>,
    /// Index in `files` of the file a case replaces.
    target: usize,
}

/// One generated case: the files of `base`, with `target` replaced by `bytes` (or, for set
/// cases, the list of files rewritten by `files`).
struct Case {
    name: String,
    base: usize,
    bytes: Option<Vec<u8>>,
    /// For set cases: the files to give instead of the base's (indices into the base's files).
    pick: Option<Vec<usize>>,
    expect: Expect,
}

/// Runs `shoal ARGS` in the project folder as [`common::Project::shoal`] does, and returns its
/// exit code, both streams and its peak resident memory (bytes). The peak is this child's own,
/// from its `wait4`: the process's `RUSAGE_CHILDREN` would also hold the children of the tests
/// that run beside this one in the same test binary.
// The child is reaped by `wait4` below, which clippy does not see as a wait.
#[allow(clippy::zombie_processes)]
fn shoal_with_peak_rss(project: &common::Project, args: &[&str]) -> (i32, String, u64) {
    use std::io::Read;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .current_dir(project.dir.path())
        .env_remove("RUST_LOG")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run shoal");
    let mut stdout_pipe = child.stdout.take().expect("stdout");
    let stdout = std::thread::spawn(move || {
        let mut bytes = Vec::new();
        stdout_pipe.read_to_end(&mut bytes).map(|_| bytes)
    });
    let mut stderr = Vec::new();
    child.stderr.take().expect("stderr").read_to_end(&mut stderr).expect("read stderr");
    let stdout = stdout.join().expect("stdout reader").expect("read stdout");
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: rusage is plain integers, for which all zeros is a value.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let reaped = loop {
        // SAFETY: wait4 only writes the status and the struct it is given; it reaps our own
        // child, which `child` then never waits for (dropping a `Child` does not wait).
        let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
        if r != -1 || std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted {
            break r;
        }
    };
    assert_eq!(reaped, pid, "wait4: {}", std::io::Error::last_os_error());
    let code = if libc::WIFEXITED(status) { libc::WEXITSTATUS(status) } else { -1 };
    let said =
        format!("{}\n{}", String::from_utf8_lossy(&stdout), String::from_utf8_lossy(&stderr));
    (code, said, usage.ru_maxrss as u64 * 1024) // kilobytes on Linux
}

fn lines_of(text: &str) -> Vec<&str> {
    text.split_inclusive('\n').collect()
}

/// The index of the data line in the middle of a text file.
fn middle(lines: &[&str]) -> usize {
    (lines.len() / 2).max(1)
}

/// Replaces cell `column` of data line `line` (0 = header) with `value`.
fn set_cell(text: &str, line: usize, column: usize, value: &str) -> String {
    let mut lines: Vec<String> = lines_of(text).iter().map(|l| l.to_string()).collect();
    let ending = if lines[line].ends_with("\r\n") { "\r\n" } else { "\n" };
    let body = lines[line].trim_end_matches(['\r', '\n']).to_string();
    let mut cells: Vec<String> = body.split(',').map(str::to_owned).collect();
    cells[column] = value.to_owned();
    lines[line] = cells.join(",") + ending;
    lines.concat()
}

/// Every data line's cell `column` rewritten by `f`.
fn map_column(text: &str, column: usize, f: impl Fn(usize, &str) -> String) -> String {
    let mut out = String::new();
    for (k, line) in lines_of(text).into_iter().enumerate() {
        if k == 0 {
            out.push_str(line);
            continue;
        }
        let ending = &line[line.trim_end_matches(['\r', '\n']).len()..];
        let body = line.trim_end_matches(['\r', '\n']);
        if body.is_empty() {
            out.push_str(line);
            continue;
        }
        let mut cells: Vec<String> = body.split(',').map(str::to_owned).collect();
        cells[column] = f(k, &cells[column]);
        out.push_str(&(cells.join(",") + ending));
    }
    out
}

fn column_of(text: &str, name: &str) -> usize {
    let header = text.lines().next().unwrap().trim_end_matches('\r');
    header.split(',').position(|h| h.trim() == name).unwrap_or_else(|| panic!("no `{name}`"))
}

/// Text mutations that every CSV base gets: (name, new bytes, expectation).
fn text_cases(text: &str, x_column: usize, file: &str) -> Vec<(String, Vec<u8>, Expect)> {
    let err = || Expect::Error(file.to_owned());
    let lines = lines_of(text);
    let mid = middle(&lines);
    let lf = text.replace("\r\n", "\n");
    let mut cases: Vec<(String, Vec<u8>, Expect)> = Vec::new();
    let mut add = |name: &str, bytes: Vec<u8>, expect: Expect| {
        cases.push((name.to_owned(), bytes, expect));
    };
    // Truncations: mid-row (after the first cell of a line), to the header, to nothing.
    let cut = lines[..mid].concat().len() + lines[mid].find(',').unwrap() + 1;
    add("truncated-mid-row", text.as_bytes()[..cut].to_vec(), err());
    add("truncated-to-header", lines[0].as_bytes().to_vec(), err());
    add("truncated-to-nothing", Vec::new(), err());
    add("whitespace-only", b" \n\t\n".to_vec(), err());
    // Byte flips.
    let mut nul = text.as_bytes().to_vec();
    let at = nul.len() / 2;
    nul[at] = 0;
    add("nul-byte", nul, err());
    let mut bad_utf8 = text.as_bytes().to_vec();
    bad_utf8[at] = 0xff;
    add("invalid-utf8", bad_utf8, err());
    add("letters-in-x", set_cell(text, mid, x_column, "12a.5").into_bytes(), err());
    // Line numbers count every kind of line end (`mid` is 0-based: line mid + 1).
    let at_line = || Expect::Error(format!("{file}: line {}", mid + 1));
    let letters = set_cell(&lf, mid, x_column, "12a.5");
    add("crlf-letters-in-x", letters.replace('\n', "\r\n").into_bytes(), at_line());
    add("cr-only-letters-in-x", letters.replace('\n', "\r").into_bytes(), at_line());
    add("x-of-1e308", set_cell(text, mid, x_column, "1e308").into_bytes(), err());
    // Encodings and line ends that change nothing.
    add("byte-order-mark", [b"\xef\xbb\xbf".as_slice(), text.as_bytes()].concat(), Expect::Same);
    add("crlf", lf.replace('\n', "\r\n").into_bytes(), Expect::Same);
    add("lf", lf.clone().into_bytes(), Expect::Same);
    add("cr-only", lf.replace('\n', "\r").into_bytes(), Expect::Same);
    add("trailing-blank-lines", format!("{lf}\n\n").into_bytes(), Expect::Same);
    add("spaces-around-cells", lf.replace(',', " , ").into_bytes(), Expect::Same);
    let quoted: String = lf
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k == 0 {
                format!("{l}\n")
            } else {
                l.split(',').map(|c| format!("\"{c}\"")).collect::<Vec<_>>().join(",") + "\n"
            }
        })
        .collect();
    add("quoted-cells", quoted.into_bytes(), Expect::Same);
    let trailing: String = lf
        .lines()
        .enumerate()
        .map(|(k, l)| if k == 0 { format!("{l}\n") } else { format!("{l},\n") })
        .collect();
    add("trailing-commas", trailing.into_bytes(), Expect::Same);
    // Other separators and decimal commas.
    add("semicolons", lf.replace(',', ";").into_bytes(), err());
    add("tabs", lf.replace(',', "\t").into_bytes(), err());
    add("decimal-commas", lf.replace('.', ",").into_bytes(), err());
    add("decimal-commas-semicolons", lf.replace(',', ";").replace('.', ",").into_bytes(), err());
    // A row given twice.
    let mut twice: Vec<&str> = lines.clone();
    twice.insert(mid, lines[mid]);
    add("duplicated-row", twice.concat().into_bytes(), err());
    cases
}

/// Frame-column mutations for formats with a frame column.
fn frame_cases(text: &str, frame_column: usize, file: &str) -> Vec<(String, Vec<u8>, Expect)> {
    let err = || Expect::Error(file.to_owned());
    let mid = middle(&lines_of(text));
    let mut cases = Vec::new();
    for (name, value) in [
        ("frame-39000000", "39000000"),
        ("frame-1e12", "1000000000000"),
        ("frame-fraction", "12.5"),
        ("frame-nan", "nan"),
        ("frame-empty", ""),
    ] {
        cases.push((name.to_owned(), set_cell(text, mid, frame_column, value).into_bytes(), err()));
    }
    // Frame numbers written as floats are the same frames.
    let floats = map_column(text, frame_column, |_, c| format!("{c}.0"));
    cases.push(("frames-as-floats".to_owned(), floats.into_bytes(), Expect::Same));
    cases
}

fn npy_bytes<A: WriteNpyExt>(array: &A) -> Vec<u8> {
    let mut out = Vec::new();
    array.write_npy(&mut out).unwrap();
    out
}

/// A raw .npy with the given header dict and payload.
fn raw_npy(header: &str, payload: &[u8]) -> Vec<u8> {
    let mut dict = header.to_owned();
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((dict.len() as u16).to_le_bytes());
    bytes.extend(dict.as_bytes());
    bytes.extend(payload);
    bytes
}

fn npy_cases(path: &Path, file: &str) -> Vec<(String, Vec<u8>, Expect)> {
    let err = || Expect::Error(file.to_owned());
    let original = std::fs::read(path).unwrap();
    let a = Array3::<f64>::read_npy(original.as_slice()).unwrap();
    let (t, n, _) = a.dim();
    let mut cases: Vec<(String, Vec<u8>, Expect)> = vec![
        ("empty-frames".into(), npy_bytes(&Array3::<f64>::zeros((0, n, 2))), err()),
        ("zero-agents".into(), npy_bytes(&Array3::<f64>::zeros((t, 0, 2))), err()),
    ];
    cases.push((
        "all-nan".into(),
        npy_bytes(&Array3::<f64>::from_elem((t, n, 2), f64::NAN)),
        err(),
    ));
    cases.push((
        "all-inf".into(),
        npy_bytes(&Array3::<f64>::from_elem((t, n, 2), f64::INFINITY)),
        err(),
    ));
    cases.push(("three-coordinates".into(), npy_bytes(&Array3::<f64>::zeros((t, n, 3))), err()));
    cases.push((
        "two-dimensional".into(),
        npy_bytes(&Array::<f64, _>::zeros(IxDyn(&[t, n * 2]))),
        err(),
    ));
    cases.push(("int64".into(), npy_bytes(&a.mapv(|v| v as i64)), err()));
    cases.push(("truncated".into(), original[..original.len() / 2].to_vec(), err()));
    cases.push(("truncated-header".into(), original[..20].to_vec(), err()));
    let mut magic = original.clone();
    magic[1] = b'X';
    cases.push(("broken-magic".into(), magic, err()));
    // A header that claims a billion frames over a few bytes: refused, never allocated.
    cases.push((
        "huge-claimed-shape".into(),
        raw_npy(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000, 100, 2), }",
            &[0; 64],
        ),
        err(),
    ));
    // The same numbers, big-endian or in Fortran order, are the same trial.
    let payload: Vec<u8> = a.iter().flat_map(|v| v.to_be_bytes()).collect();
    cases.push((
        "big-endian".into(),
        raw_npy(
            &format!("{{'descr': '>f8', 'fortran_order': False, 'shape': ({t}, {n}, 2), }}"),
            &payload,
        ),
        Expect::Same,
    ));
    let fortran: Vec<u8> = a.t().iter().flat_map(|v| v.to_le_bytes()).collect();
    cases.push((
        "fortran-order".into(),
        raw_npy(
            &format!("{{'descr': '<f8', 'fortran_order': True, 'shape': ({t}, {n}, 2), }}"),
            &fortran,
        ),
        Expect::Same,
    ));
    cases
}

/// Object arrays whose pickles would run code, or lie about their sizes.
fn pickle_cases(path: &Path, file: &str) -> Vec<(String, Vec<u8>, Expect)> {
    let err = || Expect::Error(file.to_owned());
    let header = "{'descr': '|O', 'fortran_order': False, 'shape': (), }";
    let original = std::fs::read(path).unwrap();
    let mut nested = b"\x80\x02".to_vec();
    nested.extend(std::iter::repeat_n(b']', 200_000));
    nested.push(b'.');
    let mut huge_string = b"\x80\x02X".to_vec();
    huge_string.extend(u32::MAX.to_le_bytes());
    huge_string.extend(b"abc.");
    vec![
        (
            "pickle-os-system".into(),
            raw_npy(header, b"\x80\x02cos\nsystem\nX\x05\x00\x00\x00touch\x85R."),
            err(),
        ),
        (
            "pickle-builtins-eval".into(),
            raw_npy(header, b"\x80\x02cbuiltins\neval\nX\x0a\x00\x00\x00print(\"x\")\x85R."),
            err(),
        ),
        (
            "pickle-subprocess".into(),
            raw_npy(
                header,
                b"\x80\x04\x95\x00\x00\x00\x00\x00\x00\x00\x00\x8c\nsubprocess\x8c\x05Popen\x93.",
            ),
            err(),
        ),
        ("pickle-truncated".into(), original[..original.len() / 2].to_vec(), err()),
        ("pickle-nested-200000-deep".into(), raw_npy(header, &nested), err()),
        ("pickle-huge-string-length".into(), raw_npy(header, &huge_string), err()),
    ]
}

/// The members of an .npz, rewritten with `method`.
fn rezip(path: &Path, method: zip::CompressionMethod, skip: Option<&str>) -> Vec<u8> {
    use std::io::{Read, Write};
    let mut archive = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut out = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default().compression_method(method);
    for k in 0..archive.len() {
        let mut member = archive.by_index(k).unwrap();
        let name = member.name().to_owned();
        if Some(name.as_str()) == skip {
            continue;
        }
        let mut bytes = Vec::new();
        member.read_to_end(&mut bytes).unwrap();
        out.start_file(name, options).unwrap();
        out.write_all(&bytes).unwrap();
    }
    out.finish().unwrap().into_inner()
}

fn npz_cases(path: &Path, file: &str) -> Vec<(String, Vec<u8>, Expect)> {
    let err = || Expect::Error(file.to_owned());
    let original = std::fs::read(path).unwrap();
    // Check that the rewritten archive really is compressed.
    let compressed = rezip(path, zip::CompressionMethod::Deflated, None);
    assert!(compressed.len() < original.len(), "DEFLATE made the archive smaller");
    let mut flipped = original.clone();
    // A byte inside the X member's data: its CRC no longer matches.
    let x_at = {
        let mut npz = NpzReader::new(std::fs::File::open(path).unwrap()).unwrap();
        assert!(npz.names().unwrap().iter().any(|n| n == "X"));
        let mut archive = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
        let member = archive.by_name("X.npy").unwrap();
        // Past the .npy header (128 bytes), inside the numbers.
        member.data_start() as usize + 200
    };
    flipped[x_at] ^= 0x55;
    vec![
        ("npz-deflate".into(), compressed, Expect::Same),
        (
            "npz-stored-rewritten".into(),
            rezip(path, zip::CompressionMethod::Stored, None),
            Expect::Same,
        ),
        ("npz-without-X".into(), rezip(path, zip::CompressionMethod::Stored, Some("X.npy")), err()),
        ("npz-truncated".into(), original[..original.len() / 2].to_vec(), err()),
        ("npz-flipped-byte".into(), flipped, err()),
        ("npz-that-is-text".into(), b"frame,X,Y\n0,1,1\n".to_vec(), err()),
    ]
}

fn h5_cases(path: &Path, file: &str) -> Vec<(String, Vec<u8>, Expect)> {
    let err = || Expect::Error(file.to_owned());
    let original = std::fs::read(path).unwrap();
    let mut superblock = original.clone();
    for b in &mut superblock[8..24] {
        *b ^= 0xff;
    }
    vec![
        ("h5-truncated-half".into(), original[..original.len() / 2].to_vec(), err()),
        ("h5-truncated-header".into(), original[..100].to_vec(), err()),
        ("h5-broken-superblock".into(), superblock, err()),
        ("h5-zeros".into(), vec![0; original.len()], err()),
    ]
}

fn bases(data: &Path) -> Vec<Base> {
    let d = |rel: &str| data.join(rel);
    vec![
        Base {
            key: "3dzef-long-csv",
            files: vec![d("3dzef20_cscan/3d_ZebraFish_07.csv")],
            extras: vec![],
            flags: common::ZEF_READ_FLAGS.to_vec(),
            target: 0,
        },
        Base {
            key: "teelab-per-fish-csv",
            files: (1..=5)
                .map(|k| d(&format!("teelab_5fish/Clip0036_1C_4N_E4_4_bee{k}.csv")))
                .collect(),
            extras: vec![],
            flags: vec!["--format", "per-fish-csv", "--units", "cm", "--fps", "25"],
            target: 0,
        },
        Base {
            key: "trex-csv",
            files: (0..8).map(|k| d(&format!("trex_8guppies/raw_csv/test_fish{k}.csv"))).collect(),
            extras: vec![],
            flags: vec!["--format", "trex-csv", "--units", "cm"],
            target: 0,
        },
        Base {
            key: "idtracker-csv",
            files: vec![d("idtrackerai_v6_format_example/trajectories_csv/trajectories.csv")],
            extras: vec![d("idtrackerai_v6_format_example/trajectories_csv/attributes.json")],
            flags: vec!["--format", "idtracker-csv", "--units", "px", "--scale", "2048"],
            target: 0,
        },
        Base {
            key: "npy",
            files: vec![d("trajectorytools/test_trajectories.npy")],
            extras: vec![],
            flags: vec!["--format", "npy", "--units", "px", "--scale", "2000", "--fps", "32"],
            target: 0,
        },
        Base {
            key: "idtracker-npy",
            files: vec![d("idtrackerai_v6_format_example/trajectories.npy")],
            extras: vec![],
            flags: vec!["--format", "idtracker-npy", "--units", "px", "--scale", "2048"],
            target: 0,
        },
        Base {
            key: "trex-npz",
            files: (0..8)
                .map(|k| d(&format!("trex_8guppies/corrected_npz/test_fish{k}.npz")))
                .collect(),
            extras: vec![],
            flags: vec!["--format", "trex-npz", "--units", "cm"],
            target: 0,
        },
        Base {
            key: "idtracker-h5",
            files: vec![d("idtrackerai_v6_format_example/trajectories.h5")],
            extras: vec![],
            flags: vec!["--format", "idtracker-h5", "--units", "px", "--scale", "2048"],
            target: 0,
        },
    ]
}

fn file_name(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().into_owned()
}

/// Every case of the corpus, from the bases.
fn corpus(bases: &[Base]) -> Vec<Case> {
    let mut cases = Vec::new();
    let mut push = |base: usize, list: Vec<(String, Vec<u8>, Expect)>| {
        for (name, bytes, expect) in list {
            cases.push(Case { name, base, bytes: Some(bytes), pick: None, expect });
        }
    };
    for (k, base) in bases.iter().enumerate() {
        let target = &base.files[base.target];
        let name = file_name(target);
        match base.key {
            "3dzef-long-csv" | "teelab-per-fish-csv" | "trex-csv" | "idtracker-csv" => {
                let text = std::fs::read_to_string(target).unwrap();
                let x = match base.key {
                    "3dzef-long-csv" => column_of(&text, "3d_x"),
                    "teelab-per-fish-csv" => column_of(&text, "X(cm)"),
                    "trex-csv" => column_of(&text, "X (cm)"),
                    _ => 1,
                };
                push(k, text_cases(&text, x, &name));
                if base.key != "idtracker-csv" {
                    let frame = column_of(
                        &text,
                        if base.key == "teelab-per-fish-csv" { "Frame" } else { "frame" },
                    );
                    push(k, frame_cases(&text, frame, &name));
                }
                if base.key == "3dzef-long-csv" {
                    let id = column_of(&text, "id");
                    let err = || Expect::Error(name.clone());
                    let floats = map_column(&text, id, |_, c| format!("{c}.0"));
                    let mixed = map_column(&text, id, |line, c| {
                        if line % 2 == 0 {
                            format!("{c}.0")
                        } else {
                            c.to_owned()
                        }
                    });
                    let empty = set_cell(&text, 10, id, "");
                    push(
                        k,
                        vec![
                            ("ids-as-floats".into(), floats.into_bytes(), Expect::Same),
                            ("ids-mixed-1-and-1.0".into(), mixed.into_bytes(), Expect::Same),
                            ("id-empty".into(), empty.into_bytes(), err()),
                        ],
                    );
                }
                if base.key == "trex-csv" {
                    // TRex writes inf where a fish was not tracked; other spellings of a gap
                    // are the same gaps.
                    assert!(text.contains(",inf"), "the TRex file has gaps");
                    let gap = |s: &str| text.replace(",inf", &format!(",{s}"));
                    push(
                        k,
                        vec![
                            ("gaps-as-nan".into(), gap("nan").into_bytes(), Expect::Same),
                            ("gaps-as-NaN".into(), gap("NaN").into_bytes(), Expect::Same),
                            ("gaps-as-minus-inf".into(), gap("-inf").into_bytes(), Expect::Same),
                            ("gaps-as-infinity".into(), gap("infinity").into_bytes(), Expect::Same),
                            ("gaps-as-empty".into(), gap("").into_bytes(), Expect::Same),
                        ],
                    );
                }
            }
            "npy" => push(k, npy_cases(target, &name)),
            "idtracker-npy" => push(k, pickle_cases(target, &name)),
            "trex-npz" => push(k, npz_cases(target, &name)),
            "idtracker-h5" => push(k, h5_cases(target, &name)),
            other => panic!("no cases for {other}"),
        }
    }
    // Per-individual sets: the same file twice is refused.
    let teelab = bases.iter().position(|b| b.key == "teelab-per-fish-csv").unwrap();
    let trex = bases.iter().position(|b| b.key == "trex-npz").unwrap();
    for (base, pick) in [(teelab, vec![0, 1, 2, 3, 0]), (trex, vec![0, 1, 2, 3, 4, 5, 6, 6])] {
        let twice = file_name(&bases[base].files[pick[pick.len() - 1]]);
        cases.push(Case {
            name: format!("{}-file-given-twice", bases[base].key),
            base,
            bytes: None,
            pick: Some(pick),
            expect: Expect::Error(twice),
        });
    }
    cases
}

/// Writes the case's files into `dir` and returns the files to import.
fn materialise(base: &Base, case: &Case, dir: &Path) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    let mut written = Vec::new();
    for (k, original) in base.files.iter().enumerate() {
        let dest = dir.join(file_name(original));
        match (&case.bytes, k == base.target) {
            (Some(bytes), true) => std::fs::write(&dest, bytes).unwrap(),
            _ => {
                std::fs::copy(original, &dest).unwrap();
            }
        }
        written.push(dest);
    }
    for extra in &base.extras {
        std::fs::copy(extra, dir.join(file_name(extra))).unwrap();
    }
    match &case.pick {
        Some(pick) => pick.iter().map(|&k| written[k].clone()).collect(),
        None => written,
    }
}

/// Runs `shoal import` on `files`, returning the exit code, both streams, the output and the
/// import's peak resident memory (bytes).
fn import(
    project: &common::Project,
    base: &Base,
    files: &[PathBuf],
    out: &Path,
) -> (i32, String, u64) {
    let mut args: Vec<String> = vec!["import".into()];
    args.extend(files.iter().map(|f| f.to_string_lossy().into_owned()));
    args.extend(base.flags.iter().map(|s| s.to_string()));
    args.extend(["--out".into(), out.to_string_lossy().into_owned()]);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    shoal_with_peak_rss(project, &refs)
}

#[test]
fn every_broken_or_unusual_tracker_file_is_refused_by_name_or_read_as_the_original() {
    let Some(data) = common::shared_data() else { return };
    let project = common::Project::with_config("[arena]\nwidth = 2.0\nheight = 2.0\n");
    let bases = bases(&data);
    let mut baselines = Vec::new();
    for (k, base) in bases.iter().enumerate() {
        let out = project.path(&format!("baseline-{k}.csv"));
        let (code, said, _) = import(&project, base, &base.files, &out);
        assert_eq!(code, 0, "{}: the unmodified files import\n{said}", base.key);
        baselines.push(std::fs::read(&out).unwrap());
    }
    let cases = corpus(&bases);
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let base = &bases[case.base];
        let dir = project.path(&format!("cases/{}/{}", base.key, case.name));
        let files = materialise(base, case, &dir);
        let out = dir.join("out.csv");
        let (code, said, peak) = import(&project, base, &files, &out);
        let label = format!("{}/{}", base.key, case.name);
        if peak > 200 << 20 {
            failures.push(format!("{label}: peak RSS {} MB", peak >> 20));
        }
        if said.contains("panicked") || code == 101 || code < 0 {
            failures.push(format!("{label}: crashed (exit {code})\n{said}"));
            continue;
        }
        let leftovers: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(".shoal-tmp") || n.starts_with(".tmp"))
            .collect();
        if !leftovers.is_empty() {
            failures.push(format!("{label}: left {leftovers:?}"));
        }
        match &case.expect {
            Expect::Error(needle) => {
                if code != 1 || !said.contains("data error") || !said.contains(needle.as_str()) {
                    failures.push(format!(
                        "{label}: expected a data error naming {needle}, got exit {code}:\n{said}"
                    ));
                }
                if out.exists() {
                    failures.push(format!("{label}: wrote {} although it failed", out.display()));
                }
            }
            Expect::Same => {
                let same =
                    code == 0 && std::fs::read(&out).ok().as_ref() == Some(&baselines[case.base]);
                if !same {
                    failures.push(format!(
                        "{label}: expected the original's output, got exit {code}:\n{said}"
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n\n")
    );
}
