//! Where one revolution ends and the next begins: the points cut at the azimuth's wrap.

use super::capture::*;
use crate::velodyne::{DataPacket, Return};

/// The state of the revolution cutter: the rotation's clockwise azimuth at the last return,
/// and the lasers' azimuth offsets.
pub(super) struct Cut<'a> {
    pub(super) previous: &'a mut Option<f32>,
    pub(super) offsets: &'a [f32],
}

/// Cuts the scan after a packet's returns were appended to it (from `start`): a new scan
/// begins where the rotation's clockwise azimuth (Velodyne's, 0 at the front: a return's,
/// its laser's azimuth offset taken off, so that the VLP-32C's ±4.2° lasers do not cut a
/// revolution twice) wraps back through 0; a packet without returns tells it by its first
/// block. `base` is the packet's top of the hour, µs after the epoch: a scan's start time
/// is noted with its first return.
pub(super) fn cut_revolutions(
    out: &mut Capture,
    scan: &mut Vec<Return>,
    start: usize,
    cut: Cut<'_>,
    packet: &DataPacket,
    base: u64,
) {
    let Cut { previous, offsets } = cut;
    use std::f32::consts::TAU;
    let clockwise = |r: &Return| {
        // The offsets are a few degrees: one turn added or taken off brings it to [0, 2π).
        let mut ccw = r.azimuth - offsets.get(usize::from(r.laser)).copied().unwrap_or(0.0);
        if ccw < 0.0 {
            ccw += TAU;
        } else if ccw >= TAU {
            ccw -= TAU;
        }
        if ccw > 0.0 {
            TAU - ccw
        } else {
            0.0
        }
    };
    let wraps =
        |previous: Option<f32>, cw: f32| previous.is_some_and(|p| cw + std::f32::consts::PI < p);
    if start == 0 {
        if let Some(first) = scan.first() {
            out.scan_start_us.push(base as f64 + first.time_us);
        }
    }
    if scan.len() == start {
        let cw = (f32::from(packet.blocks[0].azimuth) / 100.0).to_radians();
        if wraps(*previous, cw) && !scan.is_empty() {
            out.scans.push(std::mem::take(scan));
        }
        *previous = Some(cw);
        return;
    }
    let mut i = start;
    while i < scan.len() {
        let cw = clockwise(&scan[i]);
        if wraps(*previous, cw) && i > 0 {
            // The returns from the wrap on begin the next scan.
            let mut next = Vec::with_capacity(i + i / 8);
            next.extend_from_slice(&scan[i..]);
            scan.truncate(i);
            out.scan_start_us.push(base as f64 + next[0].time_us);
            out.scans.push(std::mem::replace(scan, next));
            i = 0;
        }
        *previous = Some(cw);
        i += 1;
    }
}

/// Keeps the first [`KEPT_REASONS`] skipped packets.
pub(super) fn keep(skipped: &mut Vec<Skipped>, record: usize, offset: usize, reason: String) {
    if skipped.len() < KEPT_REASONS {
        skipped.push(Skipped {
            record,
            offset,
            reason,
        });
    }
}
