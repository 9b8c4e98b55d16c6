//! The C99 gain-schedule lookup (`gains_schedule.h`) against the JSON table it was written
//! with: compiled with `cc -std=c99 -Wall -Wextra -Werror -pedantic`, run, and compared bit for
//! bit with the same interpolation done in Rust on the JSON's numbers.

use autotuner::schedule::{Point, Schedule};
use landing::control::Gains;
use landing::ProfileKind;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_autotuner");

#[test]
fn c_lookup_equals_the_json_table_interpolated() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("schedule");
    let r = Command::new(BIN)
        .args([
            "schedule",
            "--backend",
            "native",
            "--profile",
            "minimum_energy",
            "--profile",
            "velocity_penalized",
            "--altitudes",
            "1,3",
            "--alt-step",
            "0.5",
            "--starts",
            "2",
            "--max-iters",
            "25",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("schedule.json")).expect("json")).expect("parses");
    let probes = [0.2, 1.0, 1.1, 1.5, 1.77, 2.0, 2.25, 2.999, 3.0, 7.0];
    let mut program = String::from("#include <stdio.h>\n#include \"gains_schedule.h\"\nint main(void) {\n");
    program.push_str("    static const double h[] = {");
    for p in probes {
        program.push_str(&format!("{p:?}, "));
    }
    program.push_str("};\n    int i;\n    for (i = 0; i < (int)(sizeof h / sizeof h[0]); i++) {\n");
    for name in ["MINIMUM_ENERGY", "VELOCITY_PENALIZED"] {
        program.push_str(&format!(
            "        {{ autotuner_schedule_point_t g = autotuner_schedule_lookup(AUTOTUNER_SCHEDULE_{name}, AUTOTUNER_SCHEDULE_{name}_N, h[i]);\n          printf(\"%a %a %a\\n\", g.kp, g.ki, g.kd); }}\n"
        ));
    }
    program.push_str("    }\n    return 0;\n}\n");
    let c = out.join("probe.c");
    std::fs::write(&c, program).expect("write");
    let exe = out.join("probe");
    let cc = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"])
        .arg(&c)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("no C compiler `cc`: {e}"));
    assert!(cc.status.success(), "cc: {}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(&exe).output().expect("probe runs");
    assert!(run.status.success());
    let lines: Vec<String> = String::from_utf8(run.stdout)
        .expect("utf8")
        .lines()
        .map(str::to_string)
        .collect();
    let schedules: Vec<Schedule> = json["schedules"]
        .as_array()
        .expect("schedules")
        .iter()
        .map(|s| Schedule {
            profile: s["profile"]
                .as_str()
                .expect("profile")
                .parse::<ProfileKind>()
                .expect("kind"),
            points: s["points"]
                .as_array()
                .expect("points")
                .iter()
                .map(|p| Point {
                    h_start: p["h_start"].as_f64().expect("h"),
                    gains: Gains {
                        kp: p["gains"]["kp"].as_f64().expect("kp"),
                        ki: p["gains"]["ki"].as_f64().expect("ki"),
                        kd: p["gains"]["kd"].as_f64().expect("kd"),
                    },
                    cost: p["cost"].as_f64().expect("cost"),
                })
                .collect(),
            checks: Vec::new(),
        })
        .collect();
    assert_eq!(schedules.len(), 2);
    assert_eq!(schedules[0].points.len(), 5);
    assert_eq!(lines.len(), 2 * probes.len());
    let hex = |x: f64| -> String {
        // printf's %a for a normal double: 0x1.<13 hex digits, trailing zeros dropped>p<exp>.
        if x == 0.0 {
            return "0x0p+0".into();
        }
        let bits = x.to_bits();
        let sign = if bits >> 63 == 1 { "-" } else { "" };
        let exp = ((bits >> 52) & 0x7ff) as i64 - 1023;
        let mant = bits & ((1u64 << 52) - 1);
        let mut m = format!("{mant:013x}");
        while m.ends_with('0') {
            m.pop();
        }
        let dot = if m.is_empty() { String::new() } else { format!(".{m}") };
        format!("{sign}0x1{dot}p{exp:+}")
    };
    for (i, h) in probes.iter().enumerate() {
        for (j, s) in schedules.iter().enumerate() {
            let g = s.lookup(*h);
            let want = format!("{} {} {}", hex(g.kp), hex(g.ki), hex(g.kd));
            assert_eq!(lines[2 * i + j], want, "{} at h = {h}", s.profile);
        }
    }
}
