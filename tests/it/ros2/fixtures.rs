//! The golden fixtures of `ros2/tests/fixtures/` are exactly what `tests/ros2/make_fixtures.py`
//! writes with rosbags 0.11.9 and eclipse-zenoh 1.10.2: nobody edited them by hand, and the
//! independent implementation still agrees.

use wheelchair_tests::repo_root;

use super::{python, require_python_packages};

#[test]
fn committed_fixtures_are_what_rosbags_writes() {
    require_python_packages();
    let dir = tempfile::tempdir().expect("tempdir");
    let out = std::process::Command::new(python())
        .arg(repo_root().join("tests/ros2/make_fixtures.py"))
        .arg(dir.path())
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "make_fixtures.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let committed = repo_root().join("ros2/tests/fixtures");
    let mut names: Vec<_> = std::fs::read_dir(dir.path())
        .expect("generated")
        .map(|e| e.expect("entry").file_name())
        .collect();
    names.sort();
    let mut committed_names: Vec<_> = std::fs::read_dir(&committed)
        .expect("committed fixtures")
        .map(|e| e.expect("entry").file_name())
        .collect();
    committed_names.sort();
    assert_eq!(names, committed_names, "the fixture files differ");
    for name in names {
        let generated = std::fs::read(dir.path().join(&name)).expect("generated file");
        let kept = std::fs::read(committed.join(&name)).expect("committed file");
        assert!(
            generated == kept,
            "{}: the committed fixture is not what rosbags writes (regenerate with \
             `python3 tests/ros2/make_fixtures.py`)",
            name.to_string_lossy()
        );
    }
}
