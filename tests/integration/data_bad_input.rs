//! Bad input through the library: each fault gives a `DataError` that names the file, the line
//! or frame, and what was wrong; none panics.

use std::path::{Path, PathBuf};

use shoal::data::canonical::read_csv;
use shoal::data::import::load_source;
use shoal::data::readers::read;
use shoal::data::{Arena, Format, LongColumns, SourceSpec, Units};
use shoal::error::Location;
use shoal::{DataError, Error};

/// Reads a single-file trial.
fn read_one(path: &Path, format: &Format) -> shoal::Result<shoal::data::readers::RawRecording> {
    read(&[path.to_path_buf()], format)
}

fn write(dir: &Path, name: &str, content: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, content).unwrap();
    path
}

/// The `DataError` of a failed read, checking that it names `file`.
fn data_error<T: std::fmt::Debug>(result: Result<T, Error>, file: &Path) -> DataError {
    match result {
        Err(Error::Data(e)) => {
            assert_eq!(e.file, file, "{e}");
            e
        }
        other => panic!("expected a data error about {}, got {other:?}", file.display()),
    }
}

fn long() -> Format {
    Format::LongCsv(LongColumns::default())
}

fn arena() -> Arena {
    Arena { width: 1.0, height: 1.0 }
}

#[test]
fn empty_files_are_refused_in_every_text_format() {
    let dir = tempfile::tempdir().unwrap();
    let empty = write(dir.path(), "empty.csv", b"");
    for format in [long(), Format::IdtrackerCsv, Format::TrexCsv, Format::PerFishCsv] {
        let e = data_error(read_one(&empty, &format), &empty);
        assert!(e.message.contains("empty"), "{}: {e}", format.name());
    }
    let e = data_error(read_csv(&empty, 15.0, arena()), &empty);
    assert_eq!(e.location, Location::Line(1), "{e}");
    let e = data_error(read_one(&empty, &Format::Auto), &empty);
    assert!(e.message.contains("empty"), "{e}");
}

#[test]
fn header_only_files_name_line_2() {
    let dir = tempfile::tempdir().unwrap();
    for (format, header) in [
        (long(), "frame,id,x,y\n"),
        (Format::IdtrackerCsv, "time,x1,y1\n"),
        (Format::PerFishCsv, "Frame,X(cm),Y(cm)\n"),
        (Format::TrexCsv, "frame,X (cm),Y (cm),missing\n"),
    ] {
        let path = write(dir.path(), "h.csv", header.as_bytes());
        let e = data_error(read_one(&path, &format), &path);
        assert_eq!(e.location, Location::Line(2), "{e}");
        assert!(e.message.contains("no data rows"), "{e}");
    }
    let path = write(dir.path(), "c.csv", b"frame,agent,x,y\n");
    let e = data_error(read_csv(&path, 15.0, arena()), &path);
    assert_eq!(e.location, Location::Line(2), "{e}");
}

#[test]
fn missing_or_misspelled_columns_name_the_column_and_header() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "l.csv", b"frme,id,x,y\n0,1,0.5,0.5\n");
    let e = data_error(read_one(&path, &long()), &path);
    assert_eq!(e.location, Location::Line(1));
    assert!(e.message.contains("`frame`") && e.message.contains("frme,id,x,y"), "{e}");

    let path = write(dir.path(), "t.csv", b"frame,X (cm),missing\n0,1,0\n");
    let e = data_error(read_one(&path, &Format::TrexCsv), &path);
    assert!(e.message.contains("`Y`"), "{e}");

    let path = write(dir.path(), "i.csv", b"time,x1,y1,x3,y3\n0,1,2,3,4\n");
    let e = data_error(read_one(&path, &Format::IdtrackerCsv), &path);
    assert!(e.message.contains("`x2`,`y2`"), "{e}");
}

#[test]
fn non_numeric_cells_name_line_column_and_text() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(Format, &str, u64, &str); 4] = [
        (long(), "frame,id,x,y\n0,1,0.5,0.5\n1,1,abc,0.5\n", 3, "abc"),
        (long(), "frame,id,x,y\n0,1,0.5,0.5\nten,1,0.5,0.5\n", 3, "ten"),
        (Format::IdtrackerCsv, "time,x1,y1\n0,1,2\n0.1,1,two\n", 3, "two"),
        (Format::PerFishCsv, "Frame,X,Y\n0,1,2\n1,1..5,2\n", 3, "1..5"),
    ];
    for (format, text, line, bad) in cases {
        let path = write(dir.path(), "n.csv", text.as_bytes());
        let e = data_error(read_one(&path, &format), &path);
        assert_eq!(e.location, Location::Line(line), "{e}");
        assert!(e.message.contains(&format!("`{bad}`")), "{e}");
    }
    let path = write(dir.path(), "c.csv", b"frame,agent,x,y\n0,0,0.5,x\n");
    let e = data_error(read_csv(&path, 15.0, arena()), &path);
    assert_eq!(e.location, Location::Line(2), "{e}");
}

#[test]
fn duplicated_rows_name_the_frame_and_both_lines() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "d.csv", b"frame,id,x,y\n0,1,0.5,0.5\n1,1,0.5,0.5\n1,1,0.6,0.5\n");
    let e = data_error(read_one(&path, &long()), &path);
    assert_eq!(e.location, Location::Line(4), "{e}");
    assert!(e.message.contains("frame 1") && e.message.contains("line 3"), "{e}");

    let path = write(dir.path(), "p.csv", b"Frame,X,Y\n0,1,1\n1,1,1\n0,2,2\n");
    let e = data_error(read_one(&path, &Format::PerFishCsv), &path);
    assert_eq!(e.location, Location::Line(4), "{e}");
    assert!(e.message.contains("frame 0 appears twice"), "{e}");
}

#[test]
fn out_of_order_frames_are_reordered_in_long_csv_only() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "l.csv", b"frame,id,x,y\n2,1,3,3\n0,1,1,1\n1,1,2,2\n");
    let raw = read(&[path], &long()).unwrap();
    assert_eq!(raw.x, vec![1.0, 2.0, 3.0]);

    let path = write(dir.path(), "w.csv", b"time,x1,y1\n0.0,1,1\n0.2,2,2\n0.1,3,3\n");
    let e = data_error(read_one(&path, &Format::IdtrackerCsv), &path);
    assert_eq!(e.location, Location::Line(4), "{e}");
    assert!(e.message.contains("does not increase"), "{e}");

    let path = write(dir.path(), "c.csv", b"frame,agent,x,y\n1,0,0.5,0.5\n0,0,0.5,0.5\n");
    let e = data_error(read_csv(&path, 15.0, arena()), &path);
    assert_eq!(e.location, Location::Line(2), "{e}");
    assert!(e.message.contains("expected frame 0 agent 0"), "{e}");
}

#[test]
fn files_of_one_trial_must_fit_together() {
    let dir = tempfile::tempdir().unwrap();
    // A per-individual file that holds two individuals.
    let one = write(dir.path(), "fish1.csv", b"Frame,X,Y\n0,1,1\n1,1,1\n");
    let two = write(dir.path(), "fish2.csv", b"Frame,X1,Y1,X2,Y2\n0,1,1,2,2\n1,1,1,2,2\n");
    let e = data_error(read(&[one.clone(), two.clone()], &Format::PerFishCsv), &two);
    assert!(e.message.contains("exactly one individual"), "{e}");

    // Files whose frames do not overlap.
    let late = write(dir.path(), "fish3.csv", b"Frame,X,Y\n5,1,1\n6,1,1\n");
    let e = data_error(read(&[one.clone(), late.clone()], &Format::PerFishCsv), &late);
    assert!(e.message.contains("do not overlap"), "{e}");

    // Different row counts are fine when frames align: the shorter file is padded with NaN.
    let short = write(dir.path(), "fish4.csv", b"Frame,X,Y\n1,3,3\n");
    let raw = read(&[one.clone(), short], &Format::PerFishCsv).unwrap();
    assert_eq!((raw.n_agents, raw.n_frames()), (2, 2));
    assert!(raw.x[1].is_nan());
    assert_eq!(raw.x[3], 3.0);

    // Several files for a single-file format.
    let a = write(dir.path(), "a.csv", b"time,x1,y1\n0,1,1\n");
    let b = write(dir.path(), "b.csv", b"time,x1,y1,x2,y2\n0,1,1,2,2\n");
    let e = data_error(read(&[a, b.clone()], &Format::IdtrackerCsv), &b);
    assert!(e.message.contains("one file"), "{e}");
}

#[test]
fn positions_far_outside_the_arena_blame_units() {
    let dir = tempfile::tempdir().unwrap();
    // Centimetres declared as metres.
    let path = write(dir.path(), "cm.csv", b"frame,id,x,y\n0,1,50,50\n1,1,51,50\n");
    let spec = SourceSpec {
        name: "lab".into(),
        format: long(),
        files: vec![path.clone()],
        units: Units::Metres,
        fps: Some(15.0),
        offset: (0.0, 0.0),
        flip_y: false,
        synthetic: false,
    };
    let e = data_error(load_source(&spec, arena(), 15.0), &path);
    assert_eq!(e.location, Location::Frame(0), "{e}");
    assert!(e.message.contains("far outside") && e.message.contains("units"), "{e}");
    let spec = SourceSpec { units: Units::Centimetres, ..spec };
    assert!(load_source(&spec, arena(), 15.0).is_ok());
}

#[test]
fn files_in_another_format_than_declared_are_named() {
    let dir = tempfile::tempdir().unwrap();
    // A real (tiny) npz archive given as CSV.
    let npz = dir.path().join("fish.npz");
    {
        let mut w = ndarray_npy::NpzWriter::new(std::fs::File::create(&npz).unwrap());
        w.add_array("X", &ndarray::Array1::from(vec![1.0f32])).unwrap();
        w.finish().unwrap();
    }
    for format in [long(), Format::TrexCsv, Format::PerFishCsv, Format::IdtrackerCsv] {
        let e = data_error(read_one(&npz, &format), &npz);
        assert!(e.message.contains("not a text file") && e.message.contains("npz"), "{e}");
    }
    let e = data_error(read_one(&npz, &Format::TrexNpz), &npz);
    assert!(e.to_string().contains("array `frame`: missing"), "{e}");
    assert!(matches!(e.location, Location::Named(_)), "{e}");

    let csv = write(dir.path(), "t.csv", b"frame,id,x,y\n0,1,0.5,0.5\n");
    for format in [Format::Npy, Format::IdtrackerNpy, Format::IdtrackerH5, Format::TrexNpz] {
        let e = data_error(read_one(&csv, &format), &csv);
        assert!(e.message.contains("not a"), "{}: {e}", format.name());
    }
    // Bytes that are no format at all, with a CSV name.
    let junk = write(dir.path(), "junk.csv", &[0xff, 0xfe, 0x00, 0x01]);
    let e = data_error(read_one(&junk, &Format::Auto), &junk);
    assert!(e.message.contains("not a text file"), "{e}");
}

#[test]
fn truncated_or_hostile_npy_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (10, 2, 2), }";
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend([0u8; 16]);
    let path = write(dir.path(), "short.npy", &bytes);
    let e = data_error(read_one(&path, &Format::Npy), &path);
    assert!(e.message.contains("float64"), "{e}");

    // An object array whose pickle calls os.system: parsed, never run, and refused.
    let header = "{'descr': '|O', 'fortran_order': False, 'shape': (), }";
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(b"\x80\x02cos\nsystem\nX\x05\x00\x00\x00touch\x85R.");
    let path = write(dir.path(), "trajectories.npy", &bytes);
    let e = data_error(read_one(&path, &Format::Auto), &path);
    assert!(e.message.contains("trajectories_csv/trajectories.csv"), "{e}");
    assert!(e.message.contains("trajectories.h5"), "{e}");
}

/// `np.savez_compressed(f, frame=[0, 1, 2], X=[10, 20, 30], Y=[5, 6, 7])` (float32): the
/// DEFLATE members that NumPy and many TRex set-ups write.
const COMPRESSED_NPZ: &[u8] = &[
    0x50, 0x4b, 0x03, 0x04, 0x2d, 0x00, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00, 0x21, 0x00, 0xb6, 0x8c,
    0x86, 0x53, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x09, 0x00, 0x14, 0x00, 0x66, 0x72,
    0x61, 0x6d, 0x65, 0x2e, 0x6e, 0x70, 0x79, 0x01, 0x00, 0x10, 0x00, 0x8c, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x4b, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x9b, 0xec, 0x17, 0xea, 0x1b,
    0x10, 0xc9, 0xc8, 0x50, 0xc6, 0x50, 0xad, 0x9e, 0x92, 0x5a, 0x9c, 0x5c, 0xa4, 0x6e, 0xa5, 0xa0,
    0x6e, 0x93, 0x66, 0xa2, 0xae, 0xa3, 0xa0, 0x9e, 0x96, 0x5f, 0x54, 0x52, 0x94, 0x98, 0x17, 0x9f,
    0x5f, 0x94, 0x92, 0x0a, 0x12, 0x77, 0x4b, 0xcc, 0x29, 0x4e, 0x05, 0x8a, 0x17, 0x67, 0x24, 0x16,
    0xa4, 0x02, 0xf9, 0x1a, 0xc6, 0x3a, 0x9a, 0x3a, 0x0a, 0xb5, 0x0a, 0x14, 0x00, 0x2e, 0x06, 0x30,
    0x68, 0xb0, 0x07, 0x12, 0x0e, 0x00, 0x50, 0x4b, 0x03, 0x04, 0x2d, 0x00, 0x00, 0x00, 0x08, 0x00,
    0x00, 0x00, 0x21, 0x00, 0x91, 0x12, 0xc7, 0xf7, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
    0x05, 0x00, 0x14, 0x00, 0x58, 0x2e, 0x6e, 0x70, 0x79, 0x01, 0x00, 0x10, 0x00, 0x8c, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x4f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x9b, 0xec, 0x17,
    0xea, 0x1b, 0x10, 0xc9, 0xc8, 0x50, 0xc6, 0x50, 0xad, 0x9e, 0x92, 0x5a, 0x9c, 0x5c, 0xa4, 0x6e,
    0xa5, 0xa0, 0x6e, 0x93, 0x66, 0xa2, 0xae, 0xa3, 0xa0, 0x9e, 0x96, 0x5f, 0x54, 0x52, 0x94, 0x98,
    0x17, 0x9f, 0x5f, 0x94, 0x92, 0x0a, 0x12, 0x77, 0x4b, 0xcc, 0x29, 0x4e, 0x05, 0x8a, 0x17, 0x67,
    0x24, 0x16, 0xa4, 0x02, 0xf9, 0x1a, 0xc6, 0x3a, 0x9a, 0x3a, 0x0a, 0xb5, 0x0a, 0x14, 0x00, 0x2e,
    0x06, 0x06, 0x05, 0x47, 0x06, 0x86, 0x05, 0x40, 0xfc, 0xc1, 0x11, 0x00, 0x50, 0x4b, 0x03, 0x04,
    0x2d, 0x00, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00, 0x21, 0x00, 0xfe, 0x0b, 0xe8, 0x0e, 0xff, 0xff,
    0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x05, 0x00, 0x14, 0x00, 0x59, 0x2e, 0x6e, 0x70, 0x79, 0x01,
    0x00, 0x10, 0x00, 0x8c, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x4f, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x9b, 0xec, 0x17, 0xea, 0x1b, 0x10, 0xc9, 0xc8, 0x50, 0xc6, 0x50, 0xad, 0x9e,
    0x92, 0x5a, 0x9c, 0x5c, 0xa4, 0x6e, 0xa5, 0xa0, 0x6e, 0x93, 0x66, 0xa2, 0xae, 0xa3, 0xa0, 0x9e,
    0x96, 0x5f, 0x54, 0x52, 0x94, 0x98, 0x17, 0x9f, 0x5f, 0x94, 0x92, 0x0a, 0x12, 0x77, 0x4b, 0xcc,
    0x29, 0x4e, 0x05, 0x8a, 0x17, 0x67, 0x24, 0x16, 0xa4, 0x02, 0xf9, 0x1a, 0xc6, 0x3a, 0x9a, 0x3a,
    0x0a, 0xb5, 0x0a, 0x14, 0x00, 0x2e, 0x06, 0x86, 0x05, 0x0e, 0x0c, 0x0c, 0x07, 0x80, 0xf8, 0x81,
    0x03, 0x00, 0x50, 0x4b, 0x01, 0x02, 0x2d, 0x03, 0x2d, 0x00, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00,
    0x21, 0x00, 0xb6, 0x8c, 0x86, 0x53, 0x4b, 0x00, 0x00, 0x00, 0x8c, 0x00, 0x00, 0x00, 0x09, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x01, 0x00, 0x00, 0x00, 0x00,
    0x66, 0x72, 0x61, 0x6d, 0x65, 0x2e, 0x6e, 0x70, 0x79, 0x50, 0x4b, 0x01, 0x02, 0x2d, 0x03, 0x2d,
    0x00, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00, 0x21, 0x00, 0x91, 0x12, 0xc7, 0xf7, 0x4f, 0x00, 0x00,
    0x00, 0x8c, 0x00, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x80, 0x01, 0x86, 0x00, 0x00, 0x00, 0x58, 0x2e, 0x6e, 0x70, 0x79, 0x50, 0x4b, 0x01, 0x02,
    0x2d, 0x03, 0x2d, 0x00, 0x00, 0x00, 0x08, 0x00, 0x00, 0x00, 0x21, 0x00, 0xfe, 0x0b, 0xe8, 0x0e,
    0x4f, 0x00, 0x00, 0x00, 0x8c, 0x00, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x80, 0x01, 0x0c, 0x01, 0x00, 0x00, 0x59, 0x2e, 0x6e, 0x70, 0x79, 0x50,
    0x4b, 0x05, 0x06, 0x00, 0x00, 0x00, 0x00, 0x03, 0x00, 0x03, 0x00, 0x9d, 0x00, 0x00, 0x00, 0x92,
    0x01, 0x00, 0x00, 0x00, 0x00,
];

#[test]
fn compressed_npz_is_read_like_a_stored_one() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "fish0.npz", COMPRESSED_NPZ);
    let raw = read_one(&path, &Format::TrexNpz).unwrap();
    assert_eq!((raw.n_agents, raw.n_frames()), (1, 3));
    assert_eq!(raw.x, vec![10.0, 20.0, 30.0]);
    assert_eq!(raw.y, vec![5.0, 6.0, 7.0]);
}
