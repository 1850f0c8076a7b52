#pragma once
// The binary form of a job's time series in the `series` table: a table of doubles
// (rows x columns, row-major in memory) encoded column by column, each column either as
// XOR-delta bit packing (Pelkonen et al., "Gorilla: A Fast, Scalable, In-Memory Time
// Series Database", VLDB 2015, section 4.1.2) or raw little-endian float64, whichever is
// smaller. Lossless to the bit: decode(encode(x)) reproduces every double exactly,
// NaN payloads, signed zeros, infinities and subnormals included.
//
// Why not zlib or zstd: the project depends on no compression library, and the store must
// not add one. XOR packing needs none and costs 15-60 ns a value. On the series of a
// shortened examples/scenes/quick.json run (500 samples) it takes 64 % of raw: a force
// that stays zero costs 1 bit a sample, time and the wall force about 7 bytes, and the
// displacements, whose low bits are noise, stay raw. It never costs more than raw plus 9
// bytes a column, because a column that would grow is stored raw.
//
// Layout (all integers little-endian):
//   "GDS" 0x01            magic and format version
//   uint32 columns, uint64 rows
//   per column: uint8 method (0 raw, 1 xor), uint64 payload bytes, payload
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "results/error.hpp"

namespace granudamp::results {

// `values` is row-major, `columns` per row; its size must be a multiple of `columns`
// (StoreError otherwise).
std::string encode_series(std::span<const double> values, std::size_t columns);

// The inverse of encode_series, row-major. A blob that is truncated, has trailing bytes, a
// wrong magic or an unknown method is a StoreError saying which.
std::vector<double> decode_series(std::string_view blob);

}  // namespace granudamp::results
