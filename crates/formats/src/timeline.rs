//! Which data packets of a capture are in line with the packets around them, judged over
//! the whole capture before any is decoded — so that one packet stamped in the future does
//! not make every later one "out of order", and one stamped in the past does not open a gap.
//!
//! Each data packet has two clocks: its own timestamp (the sensor's, µs past the hour,
//! unwrapped across hours) and its record's capture time (the recording machine's). Their
//! difference, the *offset*, is constant but for the capture's jitter and the two clocks'
//! drift; a real gap (packets lost, a pause) moves both clocks alike, while a damaged
//! timestamp moves one. So, in two steps:
//!
//! 1. **Off the capture clock.** A packet whose offset is further than a threshold from the
//!    median offset of the [`WINDOW`] packets around it is dropped. The threshold is
//!    [`OFFSET_FLOOR_US`] or [`OFFSET_SCALES`] times the capture's median such distance,
//!    whichever is larger (captures recorded in bursts have jitter of ~10 ms), unless its
//!    own timestamp is at most two packet periods on from a neighbour's or before it (then
//!    the capture clock was off, as where a driver stamps a message's last packet with the
//!    next message's time; a run of packets copied from elsewhere is left to step 2). A capture
//!    whose records carry no time (pcapng simple packet blocks) skips this step; a
//!    timestamp past the hour (≥ 3,600 s) is dropped outright.
//! 2. **Out of order.** Of the rest, the longest run in file order whose timestamps rise
//!    strictly is kept (a longest increasing subsequence, O(n log n)); each other packet is
//!    *duplicated* (its timestamp that of a kept packet), *out of order* (earlier
//!    than the kept packet before it) or *ahead* (later than the kept packet after it).
//!
//! What it holds is two words per data packet (the capture's records are ~1,250 bytes
//! each): the timestamps, and the fates of the few dropped.

/// Packets on either side whose offsets a packet's is judged against.
pub const WINDOW: usize = 32;
/// The least threshold of step 1, µs.
pub const OFFSET_FLOOR_US: u64 = 20_000;
/// The threshold of step 1 in the capture's median distance from the local median.
pub const OFFSET_SCALES: u64 = 10;
/// µs in an hour: a packet's timestamp is µs past the hour, below this.
pub const HOUR_US: u64 = 3_600_000_000;

/// Why a packet is dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    /// Its timestamp is an hour or more past the hour.
    PastTheHour,
    /// Its offset is this far (µs) from the packets around it.
    OffTheClock(i64),
    /// It repeats the timestamp of a kept packet.
    Duplicated,
    /// It is this much (µs) earlier than the kept packet before it.
    Earlier(u64),
    /// It is this much (µs) later than the kept packet after it.
    Ahead(u64),
}

impl Fate {
    /// What is wrong, in words.
    pub fn reason(&self) -> String {
        match self {
            Fate::PastTheHour => "timestamp an hour or more past the hour".into(),
            Fate::OffTheClock(off) => format!(
                "timestamp {:+.3} s off the capture clock's line through the {} packets around it",
                *off as f64 * 1e-6,
                2 * WINDOW
            ),
            Fate::Duplicated => "the same timestamp as a packet kept (duplicated)".into(),
            Fate::Earlier(us) => format!("timestamp {us} µs earlier than the packet before"),
            Fate::Ahead(us) => format!(
                "timestamp {us} µs later than the packet after it (out of line with the packets around it)"
            ),
        }
    }
}

/// The timestamps of a capture's data packets and which are dropped.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Timeline {
    /// Per data packet (in file order), its timestamp unwrapped, µs after the epoch.
    pub device_us: Vec<u64>,
    /// The dropped packets by index, in order, and why.
    pub dropped: Vec<(usize, Fate)>,
}

impl Timeline {
    /// Judges the packets whose unwrapped timestamps are `device_us` (µs after the epoch;
    /// `toh_us` their raw time past the hour) and whose records were captured at
    /// `capture_us`.
    pub fn judge(device_us: Vec<u64>, toh_us: &[u32], capture_us: &[u64]) -> Timeline {
        let n = device_us.len();
        let mut fate: Vec<Option<Fate>> = vec![None; n];
        for (f, &t) in fate.iter_mut().zip(toh_us) {
            if u64::from(t) >= HOUR_US {
                *f = Some(Fate::PastTheHour);
            }
        }
        let timed = capture_us.windows(2).any(|w| w[0] != w[1]);
        if timed {
            off_the_clock(&device_us, capture_us, &mut fate);
        }
        rising(&device_us, &mut fate);
        let dropped = fate
            .iter()
            .enumerate()
            .filter_map(|(i, f)| f.map(|f| (i, f)))
            .collect();
        Timeline { device_us, dropped }
    }
}

/// Step 1: drops the packets whose offset is off the line of the packets around them.
fn off_the_clock(device_us: &[u64], capture_us: &[u64], fate: &mut [Option<Fate>]) {
    let idx: Vec<usize> = (0..device_us.len())
        .filter(|&i| fate[i].is_none())
        .collect();
    let m = idx.len();
    if m < 3 {
        return;
    }
    let offsets: Vec<i64> = idx
        .iter()
        .map(|&i| capture_us[i] as i64 - device_us[i] as i64)
        .collect();
    let medians = local_medians(&offsets);
    let distance: Vec<(i64, u64)> = offsets
        .iter()
        .zip(&medians)
        .map(|(&o, &med)| (o - med, (o - med).unsigned_abs()))
        .collect();
    let mut sorted: Vec<u64> = distance.iter().map(|d| d.1).collect();
    let (_, &mut typical, _) = sorted.select_nth_unstable(m / 2);
    let threshold = OFFSET_FLOOR_US.max(OFFSET_SCALES.saturating_mul(typical));
    // A packet whose own timestamp runs on from a neighbour's (or on to it) by about a packet
    // period is kept whatever its capture time says: there the capture clock was off (a
    // driver stamping a packet late), not the sensor's.
    let d = |k: usize| device_us[idx[k]];
    let mut steps: Vec<u64> = (1..m)
        .filter(|&k| d(k) > d(k - 1))
        .map(|k| d(k) - d(k - 1))
        .collect();
    let period = if steps.is_empty() {
        0
    } else {
        let half = steps.len() / 2;
        *steps.select_nth_unstable(half).1
    };
    let runs_on = |a: usize, b: usize| d(b) > d(a) && d(b) - d(a) <= 2 * period;
    for (k, &(off, dist)) in distance.iter().enumerate() {
        let in_line = (k > 0 && runs_on(k - 1, k)) || (k + 1 < m && runs_on(k, k + 1));
        if dist > threshold && !in_line {
            fate[idx[k]] = Some(Fate::OffTheClock(off));
        }
    }
}

/// Per value, the median of the window of [`WINDOW`] values either side of it (moved to stay
/// within the slice at its ends; the whole slice where shorter than a window), the window
/// slid one value at a time and kept sorted.
fn local_medians(values: &[i64]) -> Vec<i64> {
    let m = values.len();
    let len = (2 * WINDOW + 1).min(m);
    let mut window: Vec<i64> = values[..len].to_vec();
    window.sort_unstable();
    let mut lo = 0;
    let mut out = Vec::with_capacity(m);
    for k in 0..m {
        while lo < k.saturating_sub(WINDOW).min(m - len) {
            let gone = window.partition_point(|&o| o < values[lo]);
            window.remove(gone);
            let new = values[lo + len];
            window.insert(window.partition_point(|&o| o < new), new);
            lo += 1;
        }
        out.push(window[len / 2]);
    }
    out
}

/// Step 2: keeps the longest strictly rising run of the packets not yet dropped; names
/// the fate of the others.
fn rising(device_us: &[u64], fate: &mut [Option<Fate>]) {
    let idx: Vec<usize> = (0..device_us.len())
        .filter(|&i| fate[i].is_none())
        .collect();
    // Taken from the last packet back, so that of runs as long the one keeping the earlier
    // packets in the file wins (a late packet is the one dropped, as a stream would):
    // tails[l] is the position in idx of the latest timestamp that starts a rising run of
    // l + 1 among the packets after it, and next[k] the packet after k in its run.
    let mut tails: Vec<usize> = Vec::new();
    let mut next: Vec<usize> = vec![usize::MAX; idx.len()];
    for k in (0..idx.len()).rev() {
        let t = device_us[idx[k]];
        let l = tails.partition_point(|&j| device_us[idx[j]] > t);
        if l > 0 {
            next[k] = tails[l - 1];
        }
        if l == tails.len() {
            tails.push(k);
        } else {
            // As late a start or later (a repeat: the earlier copy is kept).
            tails[l] = k;
        }
    }
    let mut kept = vec![false; idx.len()];
    let mut k = tails.last().copied().unwrap_or(usize::MAX);
    while k != usize::MAX {
        kept[k] = true;
        k = next[k];
    }
    // The kept packet before and after each position, to name a dropped one's fate.
    let mut before: Option<u64> = None;
    let mut after: Vec<Option<u64>> = vec![None; idx.len()];
    let mut later = None;
    for k in (0..idx.len()).rev() {
        after[k] = later;
        if kept[k] {
            later = Some(device_us[idx[k]]);
        }
    }
    // The kept timestamps rise: a repeat of any of them is found by bisection.
    let kept_times: Vec<u64> = (0..idx.len())
        .filter(|&k| kept[k])
        .map(|k| device_us[idx[k]])
        .collect();
    for (k, &i) in idx.iter().enumerate() {
        let t = device_us[i];
        if kept[k] {
            before = Some(t);
            continue;
        }
        fate[i] = Some(match (before, after[k]) {
            _ if kept_times.binary_search(&t).is_ok() => Fate::Duplicated,
            (Some(b), _) if t < b => Fate::Earlier(b - t),
            (_, Some(a)) if t > a => Fate::Ahead(t - a),
            (Some(b), _) => Fate::Earlier(b.abs_diff(t)),
            (None, _) => Fate::Ahead(0),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A VLP-16's packets 1,327 µs apart from `t0`, captured with a fixed offset and a
    /// jitter of up to `jitter` µs.
    fn stream(n: usize, jitter: u64) -> (Vec<u64>, Vec<u32>, Vec<u64>) {
        let t0 = 1_767_225_600_000_000u64;
        let device: Vec<u64> = (0..n as u64).map(|k| t0 + 1327 * k).collect();
        let toh = device.iter().map(|&d| (d % HOUR_US) as u32).collect();
        let capture = device
            .iter()
            .enumerate()
            .map(|(k, &d)| d + 5_000 + (k as u64 * 7919) % (jitter + 1))
            .collect();
        (device, toh, capture)
    }

    fn judged(device: &[u64], toh: &[u32], capture: &[u64]) -> Vec<(usize, Fate)> {
        Timeline::judge(device.to_vec(), toh, capture).dropped
    }

    #[test]
    fn a_clean_capture_keeps_every_packet_and_a_real_gap_too() {
        let (mut d, toh, mut c) = stream(500, 9_000);
        assert_eq!(judged(&d, &toh, &c), vec![]);
        // 2 s lost after packet 300: both clocks jump.
        for k in 300..500 {
            d[k] += 2_000_000;
            c[k] += 2_000_000;
        }
        assert_eq!(judged(&d, &toh, &c), vec![]);
    }

    #[test]
    fn one_packet_in_the_future_costs_only_itself() {
        let (mut d, toh, c) = stream(300, 100);
        // A flipped bit: 2^27 µs (134 s) ahead, the capture clock unmoved.
        d[10] += 1 << 27;
        let dropped = judged(&d, &toh, &c);
        assert_eq!(dropped.len(), 1);
        assert_eq!(dropped[0].0, 10);
        assert!(matches!(dropped[0].1, Fate::OffTheClock(off) if (off + (1 << 27)).abs() <= 100));
        // A small jump (5 ms, under the threshold of step 1): step 2 drops it alone.
        let (mut d, toh, c) = stream(300, 100);
        d[10] += 5_000;
        assert_eq!(judged(&d, &toh, &c), vec![(10, Fate::Ahead(5_000 - 1327))]);
        // And one in the past.
        let (mut d, toh, c) = stream(300, 100);
        d[20] -= 4_000;
        assert_eq!(
            judged(&d, &toh, &c),
            vec![(20, Fate::Earlier(4_000 - 1327))]
        );
    }

    #[test]
    fn a_run_of_future_packets_at_the_start_is_dropped_not_the_rest() {
        // 20 records of the end copied to the start.
        let (d, toh, c) = stream(876, 80);
        let mut d2: Vec<u64> = d[856..].to_vec();
        d2.extend_from_slice(&d);
        let mut c2: Vec<u64> = c[..20].to_vec();
        c2.extend_from_slice(&c);
        let mut t2: Vec<u32> = toh[856..].to_vec();
        t2.extend_from_slice(&toh);
        let dropped = judged(&d2, &t2, &c2);
        // The copies are off the capture clock (they carry its start), but run on from each
        // other: left to step 2, they repeat the originals, which are kept.
        assert_eq!(dropped.len(), 20, "{dropped:?}");
        assert!(dropped
            .iter()
            .all(|&(i, f)| i < 20 && f == Fate::Duplicated));
        // Without capture times (each record 0): the rising run keeps the 876.
        let zero = vec![0u64; d2.len()];
        assert_eq!(judged(&d2, &t2, &zero), dropped);
        // Copies of packets not kept elsewhere (the originals gone): ahead of the rest.
        let dropped = judged(&d2[..876], &t2[..876], &zero[..876]);
        assert_eq!(dropped.len(), 20);
        assert!(dropped
            .iter()
            .all(|&(i, f)| i < 20 && matches!(f, Fate::Ahead(_))));
    }

    #[test]
    fn duplicates_are_named_and_the_hour_is_checked() {
        let (d, toh, c) = stream(100, 0);
        let mut d2 = d.clone();
        let mut t2 = toh.clone();
        let mut c2 = c.clone();
        d2.insert(51, d[50]);
        t2.insert(51, toh[50]);
        c2.insert(51, c[50] + 10);
        t2[70] = HOUR_US as u32 + 5;
        let dropped = judged(&d2, &t2, &c2);
        assert_eq!(
            dropped,
            vec![(51, Fate::Duplicated), (70, Fate::PastTheHour)]
        );
        assert!(Fate::Duplicated.reason().contains("duplicated"));
    }

    #[test]
    fn a_late_capture_stamp_on_a_packet_in_line_is_no_damage() {
        // The ROS driver of nebula's VLP-32C bag stamps a message's last packet 50 ms late,
        // with the next message's time; the packets between messages are not in the bag.
        let (mut d, toh, mut c) = stream(300, 100);
        c[75] += 50_000;
        assert_eq!(judged(&d, &toh, &c), vec![]);
        for k in 76..300 {
            d[k] += 50_000;
            c[k] += 50_000;
        }
        assert_eq!(judged(&d, &toh, &c), vec![]);
        let (d, toh, c) = stream(300, 100);
        // Its own timestamp off too: dropped.
        let mut d2 = d.clone();
        d2[75] += 50_000;
        assert!(matches!(
            judged(&d2, &toh, &c)[..],
            [(75, Fate::OffTheClock(_))]
        ));
        // Both clocks 50 ms on for it alone: in line with the capture clock, left to step 2.
        let mut c2 = c.clone();
        c2[75] += 50_000;
        assert!(matches!(judged(&d2, &toh, &c2)[..], [(75, Fate::Ahead(_))]));
    }

    #[test]
    fn the_sliding_median_is_the_median_of_each_window() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        for m in [1usize, 2, 3, 64, 65, 66, 200] {
            let values: Vec<i64> = (0..m)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state % 1_000) as i64 - 500
                })
                .collect();
            let len = (2 * WINDOW + 1).min(m);
            let naive: Vec<i64> = (0..m)
                .map(|k| {
                    let lo = k.saturating_sub(WINDOW).min(m - len);
                    let mut w = values[lo..lo + len].to_vec();
                    w.sort_unstable();
                    w[len / 2]
                })
                .collect();
            assert_eq!(local_medians(&values), naive, "{m}");
        }
    }

    /// The edges of step 1: fewer than three packets are not judged; the threshold is the
    /// capture's median distance times ten (not its least), taken strictly; a packet
    /// period is the median step of the rising timestamps (not the least, nor counting
    /// repeats) and "in line" is within two of them; the last packet is judged too.
    #[test]
    fn step_one_at_its_edges() {
        // Two packets, the second's timestamp 1 s ahead: not judged by step 1.
        let (mut d, toh, c) = stream(2, 0);
        d[1] += 1_000_000;
        assert!(!matches!(
            judged(&d, &toh, &c)[..],
            [(_, Fate::OffTheClock(_))]
        ));
        // Three are judged: the third's timestamp 30 ms before the first's, the capture
        // clock rising — off the line through the other two.
        let (mut d, toh, c) = stream(3, 0);
        d[2] = d[0] - 30_000;
        assert!(matches!(
            judged(&d, &toh, &c)[..],
            [(2, Fate::OffTheClock(_))]
        ));
        // A timestamp exactly the threshold (20 ms, no jitter) ahead: not off the clock
        // (step 2 drops it as ahead).
        let (mut d, toh, c) = stream(100, 0);
        d[40] += OFFSET_FLOOR_US;
        assert_eq!(
            judged(&d, &toh, &c),
            vec![(40, Fate::Ahead(OFFSET_FLOOR_US - 1327))]
        );
        // Jitter of 0, 10, 20 and 30 ms in turn: a median distance of about 10 ms, a
        // threshold of about 100 ms; a timestamp 45 ms ahead is left to step 2.
        let (mut d, toh, mut c) = stream(200, 0);
        for (k, t) in c.iter_mut().enumerate() {
            *t += (k as u64 % 4) * 10_000;
        }
        d[101] += 45_000;
        assert!(matches!(judged(&d, &toh, &c)[..], [(101, Fate::Ahead(_))]));
        // The last packet 1 s ahead: judged like any other.
        let (mut d, toh, c) = stream(50, 0);
        d[49] += 1_000_000;
        assert!(matches!(
            judged(&d, &toh, &c)[..],
            [(49, Fate::OffTheClock(_))]
        ));
        // Every packet twice: the period is the step between the pairs, not 0, so a late
        // capture stamp on a packet in line is still no damage (only the repeats go).
        let (d, toh, c) = stream(60, 0);
        let twice = |v: &[u64]| v.iter().flat_map(|&x| [x, x]).collect::<Vec<u64>>();
        let (d2, mut c2) = (twice(&d), twice(&c));
        let t2: Vec<u32> = toh.iter().flat_map(|&x| [x, x]).collect();
        c2[41] += 50_000;
        let dropped = judged(&d2, &t2, &c2);
        assert_eq!(dropped.len(), 60, "{dropped:?}");
        assert!(
            dropped.iter().all(|&(_, f)| f == Fate::Duplicated),
            "{dropped:?}"
        );
        // A repeated timestamp does not run on from its original: a copy captured 1 s
        // late is off the clock, not a duplicate.
        let (mut d, toh, mut c) = stream(100, 0);
        d[61] = d[60];
        c[61] += 1_000_000;
        // (a real gap after it, so that it is not in line with the packet after either)
        for k in 62..100 {
            d[k] += 5_000;
            c[k] += 5_000;
        }
        assert!(matches!(
            judged(&d, &toh, &c)[..],
            [(61, Fate::OffTheClock(_))]
        ));
        // Steps of one and two periods in turn (every third packet lost): the median step
        // is two periods (2,654 µs), so a packet 3,327 µs on from the one before and 4,654
        // before the one after (2 ms gaps on both sides), its capture stamp 60 ms late, is
        // in line (within 2 × 2,654; not within 2 + 2,654), not off the clock.
        let kept: Vec<usize> = (0..300).filter(|k| k % 3 != 2).collect();
        let (d, toh, c) = stream(300, 0);
        let mut d2: Vec<u64> = kept.iter().map(|&k| d[k]).collect();
        let t2: Vec<u32> = kept.iter().map(|&k| toh[k]).collect();
        let mut c2: Vec<u64> = kept.iter().map(|&k| c[k]).collect();
        for k in 101..d2.len() {
            let gap = if k == 101 { 2_000 } else { 4_000 };
            d2[k] += gap;
            c2[k] += gap;
        }
        c2[101] += 60_000;
        assert_eq!(judged(&d2, &t2, &c2), vec![]);
    }

    #[test]
    fn jitter_of_bursts_is_no_damage() {
        // Captured in bursts: every 12 packets share one capture time (15.9 ms apart).
        let (d, toh, _) = stream(600, 0);
        let c: Vec<u64> = d
            .iter()
            .enumerate()
            .map(|(k, _)| d[k - k % 12] + 9_000)
            .collect();
        assert_eq!(judged(&d, &toh, &c), vec![]);
    }
}
