//! The random stream tags of the simulator, so that different uses of the seed never
//! share draws.

/// Random stream tags, so that different uses of the seed never share draws.
pub(crate) const STREAM_RAYS: u64 = 1;
pub(crate) const STREAM_POSE: u64 = 2;
pub(crate) const STREAM_JITTER: u64 = 3;
pub(crate) const STREAM_EDGE: u64 = 4;
