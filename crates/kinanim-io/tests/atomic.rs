//! Writing a file whole or not at all: `write_atomic`, `write_atomic_all` and
//! `commit_temporary` leave the bytes under the final name and no temporary file beside it, and
//! refuse to replace what is not a regular file, changing nothing.

use std::path::{Path, PathBuf};

use kinanim_io::{commit_temporary, write_atomic, write_atomic_all, WriteError};

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("atomic").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The folder's entries, sorted: what a reader of the folder would see.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

#[test]
fn one_file_replaces_the_old_and_leaves_no_temporary() {
    let dir = scratch("one");
    let path = dir.join("out.json");
    std::fs::write(&path, b"old, longer than the new").unwrap();
    write_atomic(&path, b"new").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new");
    assert_eq!(entries(&dir), ["out.json"]);
}

#[test]
fn many_files_land_whole_and_leave_no_temporary() {
    let dir = scratch("many");
    std::fs::create_dir(dir.join("sub")).unwrap();
    let files: Vec<(PathBuf, Vec<u8>)> =
        vec![(dir.join("a.csv"), b"1,2\n".to_vec()), (dir.join("sub/b.json"), b"{}".to_vec()), (dir.join("c"), vec![])];
    write_atomic_all(&files).unwrap();
    for (path, bytes) in &files {
        assert_eq!(&std::fs::read(path).unwrap(), bytes, "{}", path.display());
    }
    assert_eq!(entries(&dir), ["a.csv", "c", "sub"]);
    assert_eq!(entries(&dir.join("sub")), ["b.json"]);
}

#[test]
fn a_folder_is_never_replaced_and_nothing_is_left_behind() {
    let dir = scratch("folder");
    let taken = dir.join("taken");
    std::fs::create_dir(&taken).unwrap();
    assert!(matches!(write_atomic(&taken, b"x"), Err(WriteError::NotRegular { .. })));
    // The batch refuses before it renames anything: the first file does not appear either.
    let batch = vec![(dir.join("first.txt"), b"1".to_vec()), (taken.clone(), b"2".to_vec())];
    assert!(matches!(write_atomic_all(&batch), Err(WriteError::NotRegular { .. })));
    let tmp = dir.join(".made.mp4");
    std::fs::write(&tmp, b"frames").unwrap();
    assert!(matches!(commit_temporary(&tmp, &taken), Err(WriteError::NotRegular { .. })));
    assert!(taken.is_dir());
    assert_eq!(entries(&dir), ["taken"]);
}

#[test]
fn a_finished_temporary_becomes_the_file() {
    let dir = scratch("commit");
    let (tmp, path) = (dir.join(".clip.mp4.tmp1.mp4"), dir.join("clip.mp4"));
    std::fs::write(&tmp, b"frames").unwrap();
    commit_temporary(&tmp, &path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"frames");
    assert_eq!(entries(&dir), ["clip.mp4"]);
    // A temporary that is not there: an error that names the file it was to become.
    let e = commit_temporary(&dir.join(".gone"), &dir.join("gone.mp4")).unwrap_err();
    assert!(e.to_string().contains("gone.mp4: cannot write"), "{e}");
    assert_eq!(entries(&dir), ["clip.mp4"]);
}

/// Regression: every name that is not UTF-8 had the one temporary name `.out.tmpPID`, so two of
/// them in one batch shared a temporary file and one final name got the other's bytes.
#[cfg(unix)]
#[test]
fn names_that_are_not_utf8_get_their_own_temporary_files() {
    use std::os::unix::ffi::OsStrExt;
    let dir = scratch("not_utf8");
    let a = dir.join(std::ffi::OsStr::from_bytes(b"trial\xff1.json"));
    let b = dir.join(std::ffi::OsStr::from_bytes(b"trial\xfe2.json"));
    write_atomic_all(&[(a.clone(), b"first".to_vec()), (b.clone(), b"second".to_vec())]).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), b"first");
    assert_eq!(std::fs::read(&b).unwrap(), b"second");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
}
