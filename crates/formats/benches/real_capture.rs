//! Criterion benchmark of reading a real capture: VeloView's 50-revolution VLP-16 capture
//! from `../shared/real` (or the folder `DSGRID_REAL_DATA` names; 2.47 s of data, 2.6 MB;
//! skipped with a notice where absent) read whole (`read_capture`: pcap records,
//! Ethernet/IPv4/UDP, the model detection, the packets decoded into revolutions of
//! returns), read from its file a revolution at a time (`open_capture`: the two passes
//! over the file, each revolution dropped when taken, as `dsgrid run` reads a recording),
//! its model detection alone (`evidence`, the first pass over the packets' product ids and
//! timestamps) and the streaming floor, one pass summing the same bytes.
//! Targets: ≥ 100× real time (≤ 24.7 ms), the detection ≤ 5 % of the read.
//! Run: `cargo bench -p dsgrid-formats --bench real_capture`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dsgrid_formats::recording::{evidence, open_capture, read_capture, ReadOptions};

fn real(c: &mut Criterion) {
    let path = std::env::var_os("DSGRID_REAL_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| format!("{}/../../../shared/real", env!("CARGO_MANIFEST_DIR")).into())
        .join("veloview_vlp16_test_90deg_50frames.pcap");
    let Ok(bytes) = std::fs::read(&path) else {
        eprintln!("NOTICE: {} is absent: real_capture skipped", path.display());
        return;
    };
    let mut group = c.benchmark_group("real_capture");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.bench_function("read_capture", |b| {
        b.iter(|| {
            read_capture(&bytes, &ReadOptions::default())
                .unwrap()
                .scans
                .len()
        })
    });
    group.bench_function("open_capture_streamed", |b| {
        b.iter(|| {
            let mut scans = open_capture(&path, &ReadOptions::default()).unwrap();
            let mut n = 0;
            while let Some((_, scan)) = scans.next_scan().unwrap() {
                n += scan.len();
            }
            n
        })
    });
    group.bench_function("model_detection", |b| {
        b.iter(|| evidence(&bytes, None).unwrap().period_us)
    });
    group.bench_function("floor_sum_of_the_bytes", |b| {
        b.iter(|| bytes.iter().map(|&x| u64::from(x)).sum::<u64>())
    });
    group.finish();
}

criterion_group!(benches, real);
criterion_main!(benches);
