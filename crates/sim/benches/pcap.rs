//! Criterion benchmark of reading a recording: one minute of two-sensor VLP-16
//! packets — urban_static's, written by `PcapStream` into memory — read back by
//! `read_capture` (pcap records, Ethernet/IPv4/UDP, the data packet) into revolutions of returns
//! with positions and firing times. Target: ≥ 100× real time on this 2-core machine, i.e.
//! ≤ 600 ms for the minute;
//! the streaming floor, one pass summing the same bytes, is measured beside it.
//! (A real capture's read is `cargo bench -p dsgrid-formats --bench real_capture`.)
//! Run: `cargo bench -p dsgrid-sim --bench pcap`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dsgrid_formats::recording::{read_capture, ReadOptions};
use dsgrid_sim::pcap_export::PcapStream;
use dsgrid_sim::{Scenario, Simulator};

fn captures() -> Vec<Vec<u8>> {
    let path = format!(
        "{}/../../scenarios/urban_static.ron",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut scenario = Scenario::load(std::path::Path::new(&path)).unwrap();
    scenario.duration = 60.0;
    let sim = Simulator::new(&scenario);
    let mut streams: Vec<PcapStream<Vec<u8>>> = (0..scenario.sensors.len())
        .map(|k| PcapStream::new(Vec::new(), k, sim.firing(), scenario.start_time).unwrap())
        .collect();
    for k in 0..sim.frame_count() {
        let c = sim.firing().frame_cycles(k);
        let frame = sim.frame(k);
        for (stream, scan) in streams.iter_mut().zip(&frame.scans) {
            stream.add_scan(scan, c.end - c.start).unwrap();
        }
    }
    streams.into_iter().map(|s| s.finish().unwrap()).collect()
}

fn read(c: &mut Criterion) {
    let pcaps = captures();
    let bytes: usize = pcaps.iter().map(Vec::len).sum();
    eprintln!(
        "one minute, two sensors: {:.1} MB of pcap",
        bytes as f64 / 1e6
    );
    let mut group = c.benchmark_group("pcap_minute");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(bytes as u64));
    group.bench_function("read_capture", |b| {
        b.iter(|| {
            pcaps
                .iter()
                .map(|p| {
                    read_capture(p, &ReadOptions::default())
                        .unwrap()
                        .scans
                        .len()
                })
                .sum::<usize>()
        })
    });
    group.bench_function("floor_sum_of_the_bytes", |b| {
        b.iter(|| {
            pcaps
                .iter()
                .map(|p| p.iter().map(|&x| u64::from(x)).sum::<u64>())
                .sum::<u64>()
        })
    });
    group.finish();
}

criterion_group!(benches, read);
criterion_main!(benches);
