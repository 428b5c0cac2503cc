//! A bag file read for a recording, or refused where dsgrid cannot read it: ROS 2's
//! default sqlite3 storage (`.db3`, and the bag folder that holds one).
//!
//! dsgrid reads MCAP only. Reading sqlite3 would take SQLite itself — the `rusqlite` crate
//! compiles SQLite's C amalgamation (about 250,000 lines of C, a C compiler on every build
//! machine, tens of seconds of the build on two cores) — and dsgrid builds no C code. A
//! sqlite3 bag is converted once instead, by either of two tools: `ros2 bag convert` where
//! ROS 2 is installed (it has every message type the bag's nodes used), or `rosbags-convert`
//! (pure Python, `pip install rosbags`), which needs the bag's message definitions: bags of
//! ROS 2 Iron and later carry them, and it knows the standard ones (`PointCloud2`, `/tf`,
//! `Odometry`) itself; for an older bag of `velodyne_msgs` the refusal names dsgrid's
//! `scripts/velodyne_typestore.py`, a typestore with the drivers' two messages.

use std::path::{Path, PathBuf};

use crate::EvalError;

/// The first bytes of an SQLite database.
const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

/// The bytes of the bag at `file`, or an error giving the command that converts a sqlite3
/// bag (a `.db3` file or its bag folder) to MCAP.
pub fn read(file: &Path) -> Result<Vec<u8>, EvalError> {
    if file.is_dir() {
        return Err(bad(file, refusal(file)));
    }
    let bytes = dsgrid_io::read::input_bytes(file)
        .map_err(|e| EvalError::from(dsgrid_fusion::FusionError::Read(e)))?;
    if bytes.starts_with(SQLITE_MAGIC) {
        let folder = file.parent().filter(|p| p.join("metadata.yaml").is_file());
        return Err(bad(file, refusal(folder.unwrap_or(file))));
    }
    Ok(bytes)
}

/// The folder of dsgrid's scripts (`scripts/velodyne_typestore.py`): the repository's, where
/// this build's sources still are, else as the repository names it.
fn scripts_dir() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts");
    std::fs::canonicalize(&here)
        .ok()
        .filter(|d| d.join("velodyne_typestore.py").is_file())
        .unwrap_or_else(|| PathBuf::from("scripts"))
}

/// Whether the bag folder's `metadata.yaml` names a `velodyne_msgs` type (read up to 1 MiB).
fn has_velodyne_msgs(bag: &Path) -> bool {
    let folder = if bag.is_dir() {
        Some(bag)
    } else {
        bag.parent()
    };
    folder
        .and_then(|f| dsgrid_io::read::text(&f.join("metadata.yaml"), 1 << 20).ok())
        .is_some_and(|t| t.contains("velodyne_msgs/msg/"))
}

/// Why a sqlite3 bag (or a folder) is not read, and the commands that convert it.
fn refusal(bag: &Path) -> String {
    let name = bag
        .file_stem()
        .map_or("bag".into(), |s| s.to_string_lossy().into_owned());
    let out: PathBuf = bag.with_file_name(format!("{name}_mcap"));
    let velodyne = has_velodyne_msgs(bag);
    let (bag, out) = (bag.display(), out.display());
    let rosbags = if velodyne {
        // Bags before Iron carry no definitions, and rosbags knows no velodyne_msgs: the
        // drivers' two messages come from dsgrid's typestore module.
        format!(
            "or without ROS (pip install rosbags; this bag holds velodyne_msgs, whose \
             definitions dsgrid's scripts/velodyne_typestore.py gives rosbags): \
             `PYTHONPATH={} rosbags-convert --src {bag} --dst {out} --dst-storage mcap \
             --src-typestore-ref velodyne_typestore:typestore`",
            scripts_dir().display()
        )
    } else {
        format!(
            "or without ROS (pip install rosbags; the bag must carry its message \
             definitions, as bags of Iron and later do, or use standard messages only): \
             `rosbags-convert --src {bag} --dst {out} --dst-storage mcap`"
        )
    };
    format!(
        "a ROS 2 sqlite3 bag (or a bag folder), and dsgrid reads MCAP bags only (reading \
         sqlite3 needs SQLite's C library, which dsgrid does not build). Convert it once, \
         with ROS 2: `ros2 bag convert -i {bag} -o out.yaml`, out.yaml holding \
         `output_bags: [{{uri: {out}, storage_id: mcap}}]`; {rosbags}; then name \
         {out}/{name}_mcap.mcap in the recording"
    )
}

/// A recording error naming `file`.
fn bad(file: &Path, message: String) -> EvalError {
    EvalError::Recording {
        file: file.display().to_string(),
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sqlite3_bag_is_refused_with_the_commands_that_convert_it() {
        let dir = std::env::temp_dir().join(format!("dsgrid-db3-{}", std::process::id()));
        let bag = dir.join("drive");
        std::fs::create_dir_all(&bag).unwrap();
        std::fs::write(bag.join("metadata.yaml"), "rosbag2_bagfile_information:\n").unwrap();
        let db3 = bag.join("drive_0.db3");
        let mut bytes = SQLITE_MAGIC.to_vec();
        bytes.resize(4096, 0);
        std::fs::write(&db3, &bytes).unwrap();
        for path in [&db3, &bag] {
            let e = read(path).unwrap_err().to_string();
            let b = bag.display();
            assert!(
                e.contains(&format!("ros2 bag convert -i {b} -o out.yaml")),
                "{e}"
            );
            assert!(
                e.contains(&format!(
                    "rosbags-convert --src {b} --dst {b}_mcap --dst-storage mcap"
                )),
                "{e}"
            );
            assert!(e.contains(&format!("{b}_mcap/drive_mcap.mcap")), "{e}");
        }
        // A bag of the Velodyne drivers' packets: the typestore that knows their messages.
        std::fs::write(
            bag.join("metadata.yaml"),
            "rosbag2_bagfile_information:\n  topics_with_message_count:\n    - topic_metadata:\n        type: velodyne_msgs/msg/VelodyneScan\n",
        )
        .unwrap();
        let e = read(&bag).unwrap_err().to_string();
        assert!(
            e.contains("rosbags-convert --src")
                && e.contains("--src-typestore-ref velodyne_typestore:typestore")
                && e.contains(&format!("PYTHONPATH={}", scripts_dir().display())),
            "{e}"
        );
        assert!(scripts_dir().join("velodyne_typestore.py").is_file());
        // An MCAP bag is read as it is.
        let mcap = dir.join("x.mcap");
        std::fs::write(&mcap, b"\x89MCAP0\r\n").unwrap();
        assert_eq!(read(&mcap).unwrap(), b"\x89MCAP0\r\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
