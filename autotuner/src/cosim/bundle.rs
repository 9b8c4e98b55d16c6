//! `bundle`: builds the FMU libraries (release) and packs them, with their checked-in model
//! descriptions and a documentation page, into `target/fmu/{2.0,3.0}/<modelIdentifier>.fmu`.
//!
//! The model descriptions come from `modelDescription/`, which a test in each FMU crate keeps
//! equal to what the code generates; a stale one would be refused by the library at
//! instantiation (its GUID / instantiation token is a hash of the description).
//!
//! Nothing is rebuilt or rewritten that is current: [`ensure`] (what `tune`, `simulate`,
//! `evaluate` and `bench` call when no `--fmu-dir` is given) returns at once when every archive
//! is newer than every source file the FMUs are built from; otherwise it runs `cargo build`
//! (which rebuilds only what changed) and rewrites only the archives older than their library
//! or model description. A binary installed away from its source tree needs `--fmu-dir`.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use zip::write::SimpleFileOptions;

/// One FMU of the project.
#[derive(Debug, Clone, Copy)]
pub struct FmuCrate {
    /// The cargo package.
    pub package: &'static str,
    /// Its library's file stem (`lib<stem>.so`).
    pub lib_stem: &'static str,
    /// The FMI modelIdentifier.
    pub model_identifier: &'static str,
}

/// The four FMUs.
pub const FMUS: [FmuCrate; 4] = [
    FmuCrate {
        package: "fmu-plant",
        lib_stem: "fmu_plant",
        model_identifier: "QuadrotorPlant",
    },
    FmuCrate {
        package: "fmu-reference",
        lib_stem: "fmu_reference",
        model_identifier: "LandingReference",
    },
    FmuCrate {
        package: "fmu-sensing",
        lib_stem: "fmu_sensing",
        model_identifier: "AltitudeSensing",
    },
    FmuCrate {
        package: "fmu-controller",
        lib_stem: "fmu_controller",
        model_identifier: "AltitudeController",
    },
];

/// The FMI versions bundled.
pub const VERSIONS: [&str; 2] = ["2.0", "3.0"];

/// The workspace this binary was built from.
pub fn default_workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The binaries folder of `version` for this platform, and the shared library's file name.
pub fn platform(version: &str, model_identifier: &str) -> Result<(String, String), String> {
    let (os, ext) = match std::env::consts::OS {
        "linux" => ("linux", "so"),
        "macos" => ("darwin", "dylib"),
        "windows" => ("windows", "dll"),
        other => return Err(format!("no FMI platform name for the OS '{other}'")),
    };
    let arch = std::env::consts::ARCH;
    let folder = match (version, arch) {
        ("2.0", "x86_64") => format!("{os}64"),
        ("2.0", "x86") => format!("{os}32"),
        ("3.0", _) => format!("{arch}-{os}"),
        _ => return Err(format!("no FMI {version} platform name for {arch}-{os}")),
    };
    Ok((folder, format!("{model_identifier}.{ext}")))
}

fn built_library(workspace: &Path, lib_stem: &str) -> PathBuf {
    let dir = workspace.join("target").join("release");
    match std::env::consts::OS {
        "macos" => dir.join(format!("lib{lib_stem}.dylib")),
        "windows" => dir.join(format!("{lib_stem}.dll")),
        _ => dir.join(format!("lib{lib_stem}.so")),
    }
}

/// The crates and folders the FMUs are built from (relative to the workspace).
const SOURCES: [&str; 10] = [
    "Cargo.toml",
    "Cargo.lock",
    "landing",
    "fmi-slave",
    "fmu-vehicle",
    "fmu-plant",
    "fmu-reference",
    "fmu-sensing",
    "fmu-controller",
    "modelDescription",
];

/// The newest modification time under `path` (a file or a folder, recursively).
fn newest(path: &Path) -> Option<std::time::SystemTime> {
    let meta = fs::metadata(path).ok()?;
    if meta.is_file() {
        return meta.modified().ok();
    }
    fs::read_dir(path)
        .ok()?
        .flatten()
        .filter_map(|e| newest(&e.path()))
        .max()
}

fn modified(path: &Path) -> Option<std::time::SystemTime> {
    fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The archives of the bundle in `workspace/target/fmu`.
fn archives(workspace: &Path) -> Vec<PathBuf> {
    let root = workspace.join("target").join("fmu");
    let mut out = Vec::new();
    for v in VERSIONS {
        for f in FMUS {
            out.push(root.join(v).join(format!("{}.fmu", f.model_identifier)));
        }
    }
    out
}

/// `workspace/target/fmu`, bundled first unless every archive is newer than every source it is
/// built from; Err when there is neither a bundle nor a source tree to build one from.
pub fn ensure(workspace: &Path, quiet: bool) -> Result<PathBuf, String> {
    let root = workspace.join("target").join("fmu");
    if !workspace.join("Cargo.toml").is_file() {
        return Err(format!(
            "no source tree at {} to bundle the FMUs from (an installed binary?): give --fmu-dir, a folder with \
             QuadrotorPlant.fmu, LandingReference.fmu, AltitudeSensing.fmu and AltitudeController.fmu",
            workspace.display()
        ));
    }
    let oldest_archive = archives(workspace)
        .iter()
        .map(|a| modified(a))
        .collect::<Option<Vec<_>>>()
        .and_then(|t| t.into_iter().min());
    let newest_source = SOURCES.iter().filter_map(|s| newest(&workspace.join(s))).max();
    if let (Some(a), Some(s)) = (oldest_archive, newest_source) {
        if a > s {
            return Ok(root);
        }
    }
    if !quiet {
        eprintln!("bundling the FMUs ({}) ...", root.display());
    }
    bundle(workspace)?;
    Ok(root)
}

/// Builds the libraries (cargo decides whether anything changed) and writes the archives that
/// are missing or older than their library or model description. Returns every archive's path.
pub fn bundle(workspace: &Path) -> Result<Vec<PathBuf>, String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut build = Command::new(cargo);
    build
        .current_dir(workspace)
        .args(["build", "--release", "--quiet", "--lib"]);
    for f in FMUS {
        build.args(["-p", f.package]);
    }
    // Quiet builds print only errors; they go into the error message, whole.
    let out = build.output().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo build of the FMU libraries failed ({}):\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim_end()
        ));
    }
    let mut written = Vec::new();
    for f in FMUS {
        let library = fs::read(built_library(workspace, f.lib_stem))
            .map_err(|e| format!("{}: {e}", built_library(workspace, f.lib_stem).display()))?;
        for version in VERSIONS {
            let xml_path = workspace
                .join("modelDescription")
                .join(version)
                .join(format!("{}.xml", f.model_identifier));
            let xml = fs::read_to_string(&xml_path).map_err(|e| format!("{}: {e}", xml_path.display()))?;
            let out_dir = workspace.join("target").join("fmu").join(version);
            fs::create_dir_all(&out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
            let out = out_dir.join(format!("{}.fmu", f.model_identifier));
            let inputs = [modified(&built_library(workspace, f.lib_stem)), modified(&xml_path)];
            let current = modified(&out).is_some_and(|a| inputs.iter().all(|i| i.is_some_and(|i| i < a)));
            if !current {
                write_archive(&out, version, f.model_identifier, &xml, &library)?;
            }
            written.push(out);
        }
    }
    Ok(written)
}

/// Writes one archive through a temporary file and a rename, so it is whole or absent.
fn write_archive(out: &Path, version: &str, model_identifier: &str, xml: &str, library: &[u8]) -> Result<(), String> {
    let (folder, lib_name) = platform(version, model_identifier)?;
    let doc = documentation(xml, version)?;
    let tmp = out.with_extension("fmu.tmp");
    let result = (|| -> zip::result::ZipResult<()> {
        let mut zip = zip::ZipWriter::new(fs::File::create(&tmp)?);
        let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        zip.start_file("modelDescription.xml", options)?;
        zip.write_all(xml.as_bytes())?;
        zip.start_file(format!("binaries/{folder}/{lib_name}"), options)?;
        zip.write_all(library)?;
        zip.start_file("documentation/index.html", options)?;
        zip.write_all(doc.as_bytes())?;
        zip.finish()?.sync_all()?;
        Ok(())
    })();
    let renamed = result
        .map_err(|e| format!("{}: {e}", tmp.display()))
        .and_then(|()| fs::rename(&tmp, out).map_err(|e| format!("{}: {e}", out.display())));
    if renamed.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    renamed
}

/// A page listing the model's variables, read from its model description.
fn documentation(xml: &str, version: &str) -> Result<String, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("model description: {e}"))?;
    let root = doc.root_element();
    let name = root.attribute("modelName").unwrap_or("model");
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{name}</title></head><body>\n\
         <h1>{name}</h1>\n<p>{}</p>\n<p>FMI {version} co-simulation. Generated by {}.</p>\n\
         <table border=\"1\" cellpadding=\"3\">\n<tr><th>name</th><th>causality</th><th>type</th><th>unit</th>\
         <th>start</th><th>min</th><th>max</th><th>description</th></tr>\n",
        escape(root.attribute("description").unwrap_or("")),
        escape(root.attribute("generationTool").unwrap_or("")),
    );
    let vars = root
        .descendants()
        .find(|n| n.has_tag_name("ModelVariables"))
        .ok_or("model description: no ModelVariables")?;
    for v in vars.children().filter(|n| n.is_element()) {
        // FMI 2.0 nests the type in a child of ScalarVariable; FMI 3.0 names the element by it.
        let typed = v
            .children()
            .find(|n| n.is_element())
            .filter(|_| version == "2.0")
            .unwrap_or(v);
        let attr = |n: roxmltree::Node, a: &str| escape(n.attribute(a).unwrap_or(""));
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            attr(v, "name"),
            attr(v, "causality"),
            typed.tag_name().name(),
            attr(typed, "unit"),
            attr(typed, "start"),
            attr(typed, "min"),
            attr(typed, "max"),
            attr(v, "description"),
        );
    }
    s.push_str("</table>\n</body></html>\n");
    Ok(s)
}

/// `s` with the XML/HTML specials `&`, `<`, `>` and `"` escaped (for text and attribute values).
pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn current_archives_are_used_as_they_are_and_missing_sources_are_named() {
        let ws = tempfile::tempdir().expect("tempdir");
        let e = ensure(ws.path(), true).unwrap_err();
        assert!(e.contains("--fmu-dir") && e.contains("no source tree"), "{e}");
        // A "workspace" whose archives are newer than its sources: nothing is built (cargo would
        // fail here: there is nothing to build).
        fs::write(ws.path().join("Cargo.toml"), "[workspace]\n").expect("write");
        std::thread::sleep(std::time::Duration::from_millis(20));
        for a in archives(ws.path()) {
            fs::create_dir_all(a.parent().expect("parent")).expect("mkdir");
            fs::write(&a, b"archive").expect("write");
        }
        assert_eq!(
            ensure(ws.path(), true).expect("current"),
            ws.path().join("target").join("fmu")
        );
        // A source newer than the archives: it must bundle, and bundling this fake fails.
        std::thread::sleep(std::time::Duration::from_millis(20));
        fs::create_dir_all(ws.path().join("landing")).expect("mkdir");
        fs::write(ws.path().join("landing").join("lib.rs"), "").expect("write");
        let e = ensure(ws.path(), true).expect_err("a stale bundle must be rebuilt");
        assert!(e.contains("cargo build of the FMU libraries failed"), "{e}");
    }
}
