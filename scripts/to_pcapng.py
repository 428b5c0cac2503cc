"""Rewrites a classic pcap as pcapng with dpkt's writer (an independent pcapng encoder),
for dsgrid's pcapng reader to be checked against a file it did not write.

Usage: to_pcapng.py IN.pcap OUT.pcapng
"""

import sys

import dpkt

if len(sys.argv) != 3:
    sys.exit(__doc__)
with open(sys.argv[1], "rb") as f, open(sys.argv[2], "wb") as out:
    reader = dpkt.pcap.Reader(f)
    writer = dpkt.pcapng.Writer(out, snaplen=65535, linktype=reader.datalink())
    for ts, frame in reader:
        writer.writepkt(frame, ts=ts)
    writer.close()
