//! The file boundary of dsgrid: everything that crosses from the user's disk into the
//! program, or back, passes one of these small checks.
//!
//! - [`read`]: input files are read only when they are regular files and no larger than a
//!   cap, so a FIFO, a device such as `/dev/zero` or a gigabyte of garbage gives a clear
//!   error instead of a hang or an exhausted machine; a UTF-8 byte-order mark is dropped.
//! - [`name`]: a user-chosen name (a scenario's, a sensor's) becomes part of a file name
//!   only if it is made of a safe character set, so no name writes outside the output
//!   folder.
//! - [`temp`]: outputs are written under a unique temporary name and renamed when complete
//!   ([`temp::write_atomic`], the one writer of every crate's files, whose error names the
//!   path); temporary files are removed on error, on SIGINT/SIGTERM (through
//!   [`temp::remove_pending`]) and, after a SIGKILL, by the next run into the same folder.
//! - [`budget`]: what a run will allocate or write is estimated before the work starts and
//!   refused, naming the input that drives it, when it exceeds a documented budget.
//! - [`num`]: numbers in messages are printed readably (`1e308`, not 309 digits).
//! - [`seed`]: the seeds of independent random streams, one definition for the simulator
//!   and the fusion library (the one thing here not about files: it is shared by both and
//!   needs nothing but `std`).
//! - [`syntax`]: the one RON parse of scenarios and configs ([`syntax::parse_ron`]: a
//!   syntax error names file, line and column), with plainer words for parser messages that
//!   mislead ("Expected comma" for `seed: 7.5`).
//! - [`field_path`]: one field of a resolved scenario or config, named by its path
//!   (`sensor_model.alpha_fa`, `movers[0].trajectory.vx.after`), set to a new value — what a
//!   parameter study varies.
//!
//! The crate depends on nothing but `std`, `serde` and `ron` (for the one parse), so the
//! simulator and the fusion library can share it without depending on each other.

pub mod budget;
pub mod field_path;
pub mod name;
pub mod num;
pub mod read;
pub mod seed;
pub mod syntax;
pub mod temp;
