//! The agent as a ROS 2 node (issue 11), against implementations this project did not write:
//! the golden fixtures are regenerated with `rosbags` and compared with the committed ones, and
//! a fake ROS 2 base in Python (`eclipse-zenoh` + `rosbags`) drives the agent in closed loop;
//! and SPEC §10's fail-safes are timed on ROS inputs.
//! The two-process loop with `wheelchair sim-robot --ros2` is `agent/tests/it/ros2.rs`.

mod failsafe;
mod fixtures;
mod interop;

/// The Python interpreter the tests run (`PYTHON`, else `python3`).
fn python() -> String {
    std::env::var("PYTHON").unwrap_or_else(|_| "python3".into())
}

const NEEDS: &str = "pip install eclipse-zenoh==1.10.2 rosbags==0.11.9";

/// Fails the test (never skips it) when the Python packages are missing.
fn require_python_packages() {
    let check = std::process::Command::new(python())
        .args([
            "-c",
            "import importlib.metadata as m, zenoh, rosbags; \
             assert m.version('eclipse-zenoh') == '1.10.2', m.version('eclipse-zenoh'); \
             assert m.version('rosbags') == '0.11.9', m.version('rosbags')",
        ])
        .output();
    match check {
        Ok(out) if out.status.success() => {}
        Ok(out) => panic!(
            "the ROS 2 tests need the Python packages: {NEEDS}\n({})",
            String::from_utf8_lossy(&out.stderr).trim()
        ),
        Err(e) => panic!("the ROS 2 tests need python3 ({e}) and: {NEEDS}"),
    }
}
