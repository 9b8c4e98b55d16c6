//! What a test does when what it needs (the bundled FMUs) is not there.

use std::io::Write as _;

/// Whether the tests that need the FMUs must run: under CI (`CI` set to anything but empty, `0`
/// or `false`, as CI services and `.ci/run` set it) or when `REQUIRE_FMU_TESTS=1` (what
/// `scripts/run test` sets).
pub fn required() -> bool {
    let set = |name: &str| std::env::var(name).is_ok_and(|v| !matches!(v.trim(), "" | "0" | "false"));
    set("CI") || set("REQUIRE_FMU_TESTS")
}

/// The test cannot run because `why`: under CI (see [`required`]) that fails it; otherwise it
/// says so on the terminal (written to stderr directly, which the test harness does not
/// capture, so a bare `cargo test` shows it beside its counts) and the caller returns.
pub fn skip(why: &str) {
    let test = std::thread::current().name().unwrap_or("a test").to_string();
    assert!(
        !required(),
        "{test}: {why}, and CI=1 / REQUIRE_FMU_TESTS=1 requires this test to run"
    );
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED {test}: {why} (bundle with `cargo run --release -p autotuner -- bundle`, then \
         AUTOTUNER_FMU_DIR=target/fmu; under CI=1 this fails)"
    );
}
