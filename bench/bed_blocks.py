#!/usr/bin/env python3
"""How a settled bed's contacts fall over the force loop's thread blocks.

    bench/bed_blocks.py STORE JOB_ID [THREADS=2]

Reads the settled bed a job of the store started from (the `settled_beds` row of its
settle_key, in the format of sweeper/sweeps/settled_beds.cpp, version 2: granules, then the
contacts that touch) and prints, for each of THREADS equal blocks of granules by index
(the split of World::update_partition in engine/world.cpp), the touching granule pairs
whose first granule is in it and the wall contacts of its granules:

    bed: 16750 granules, 32132 touching pairs (1.92 a granule), 1627 wall contacts
    block 0 (granules 0-8374): 16191 pairs, 816 wall contacts
    ...

A force loop whose blocks hold unequal work leaves one thread waiting for the other.
Plain Python 3 standard library.
"""
import sqlite3
import struct
import sys

MAGIC = b"granudamp-settled-bed 2\n"


def read_bed(blob):
    """(granule count, [(a, b, overlap_m)]) of a version-2 blob; b < 0 is a wall."""
    if not blob.startswith(MAGIC):
        sys.exit("bed_blocks: the stored bed is not version 2 (no contacts kept)")
    at = len(MAGIC)

    def take(fmt):
        nonlocal at
        v = struct.unpack_from(fmt, blob, at)
        at += struct.calcsize(fmt)
        return v

    (n,) = take("<Q")
    at += 3 * 24 * n + 8 * n  # positions, velocities, angular velocities, radii
    at += 8 * 5  # settle report: performed, time, criterion met, kinetic energy, threshold
    at += 8  # its steps
    (source_len,) = take("<Q")
    at += source_len + 8 * 3  # source; end time, steps, wall time
    (count,) = take("<Q")
    contacts = []
    for _ in range(count):
        a, b, _x, _y, _z, overlap = take("<qq3dd")
        contacts.append((a, b, overlap))
    if at != len(blob):
        sys.exit("bed_blocks: the stored bed has trailing bytes; is the format still version 2?")
    return n, contacts


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    store, job_id = sys.argv[1], int(sys.argv[2])
    threads = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    db = sqlite3.connect(f"file:{store}?mode=ro", uri=True)
    row = db.execute("select b.blob from jobs j join settled_beds b on b.settle_key = j.settle_key "
                     "where j.id = ?", (job_id,)).fetchone()
    if row is None:
        sys.exit(f"bed_blocks: job {job_id} has no settled bed in {store}")
    n, contacts = read_bed(row[0])
    touching = [c for c in contacts if c[2] > 0]
    pairs = [c for c in touching if c[1] >= 0]
    walls = [c for c in touching if c[1] < 0]
    print(f"bed: {n} granules, {len(pairs)} touching pairs ({len(pairs) / n:.2f} a granule), "
          f"{len(walls)} wall contacts")
    begin = [n * t // threads for t in range(threads + 1)]
    for t in range(threads):
        lo, hi = begin[t], begin[t + 1]
        print(f"block {t} (granules {lo}-{hi - 1}): {sum(lo <= c[0] < hi for c in pairs)} pairs, "
              f"{sum(lo <= c[0] < hi for c in walls)} wall contacts")


if __name__ == "__main__":
    main()
