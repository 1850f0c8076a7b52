#include "results/series_codec.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>

namespace granudamp::results {
namespace {

constexpr std::string_view kMagic{"GDS\x01", 4};
enum Method : std::uint8_t { kRaw = 0, kXor = 1 };
// Gorilla's field widths: the leading-zero count is capped at 31 (5 bits), the length of
// the meaningful bits is 1..64 with 64 written as 0 (6 bits).
constexpr int kLeadBits = 5, kLengthBits = 6, kMaxLead = 31;

[[noreturn]] void corrupt(const std::string& what) {
  throw StoreError("series blob: " + what +
                   "; it was not written by encode_series, or it is damaged");
}

// Bits most significant first, packed into bytes the same way on every machine.
class BitWriter {
 public:
  explicit BitWriter(std::string& out) : out_(out) {}
  // Appends the low `count` (1..64) bits of `bits`.
  void write(std::uint64_t bits, int count) {
    while (count > 0) {
      const int room = 8 - used_;
      const int take = std::min(room, count);
      const auto chunk = static_cast<unsigned>((bits >> (count - take)) & ((1u << take) - 1u));
      current_ = static_cast<std::uint8_t>(current_ | (chunk << (room - take)));
      used_ += take;
      count -= take;
      if (used_ == 8) flush();
    }
  }
  // Pads the last byte with zeros.
  void finish() {
    if (used_ > 0) flush();
  }

 private:
  void flush() {
    out_.push_back(static_cast<char>(current_));
    current_ = 0;
    used_ = 0;
  }
  std::string& out_;
  std::uint8_t current_ = 0;
  int used_ = 0;
};

class BitReader {
 public:
  explicit BitReader(std::string_view in) : in_(in) {}
  std::uint64_t read(int count) {
    std::uint64_t bits = 0;
    while (count > 0) {
      if (byte_ >= in_.size()) corrupt("an XOR-packed column ends early");
      const int room = 8 - used_;
      const int take = std::min(room, count);
      const auto current = static_cast<std::uint8_t>(in_[byte_]);
      const unsigned chunk = (current >> (room - take)) & ((1u << take) - 1u);
      bits = (bits << take) | chunk;
      used_ += take;
      count -= take;
      if (used_ == 8) {
        ++byte_;
        used_ = 0;
      }
    }
    return bits;
  }
  // Bytes touched so far, the partly read one included.
  std::size_t bytes_used() const { return byte_ + (used_ > 0 ? 1 : 0); }

 private:
  std::string_view in_;
  std::size_t byte_ = 0;
  int used_ = 0;
};

void put_u64(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xffu));
}

std::uint64_t get_u64(std::string_view in, std::size_t& at, int bytes, const char* what) {
  if (in.size() - at < static_cast<std::size_t>(bytes)) corrupt(std::string("no room for ") + what);
  std::uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) {
    value |= std::uint64_t{static_cast<std::uint8_t>(in[at + i])} << (8 * i);
  }
  at += bytes;
  return value;
}

// Each value XOR the previous one (the first XOR 0): '0' for a repeat; '10' and the
// meaningful bits when they fit the previous leading/trailing-zero window; '11', the
// leading-zero count, the length and the bits otherwise.
std::string xor_column(std::span<const double> values, std::size_t column, std::size_t columns) {
  std::string out;
  BitWriter writer(out);
  std::uint64_t previous = 0;
  int window_lead = -1, window_trail = 0;
  for (std::size_t i = column; i < values.size(); i += columns) {
    const auto bits = std::bit_cast<std::uint64_t>(values[i]);
    const std::uint64_t delta = bits ^ previous;
    previous = bits;
    if (delta == 0) {
      writer.write(0b0, 1);
      continue;
    }
    const int lead = std::min(std::countl_zero(delta), kMaxLead);
    const int trail = std::countr_zero(delta);
    if (window_lead >= 0 && lead >= window_lead && trail >= window_trail) {
      writer.write(0b10, 2);
      writer.write(delta >> window_trail, 64 - window_lead - window_trail);
    } else {
      const int length = 64 - lead - trail;
      writer.write(0b11, 2);
      writer.write(static_cast<std::uint64_t>(lead), kLeadBits);
      writer.write(static_cast<std::uint64_t>(length & 63), kLengthBits);
      writer.write(delta >> trail, length);
      window_lead = lead;
      window_trail = trail;
    }
  }
  writer.finish();
  return out;
}

void unxor_column(std::string_view payload, std::vector<double>& values, std::size_t column,
                  std::size_t columns) {
  BitReader reader(payload);
  std::uint64_t previous = 0;
  int window_lead = -1, window_trail = 0;
  for (std::size_t i = column; i < values.size(); i += columns) {
    std::uint64_t delta = 0;
    if (reader.read(1) == 1) {
      if (reader.read(1) == 0) {
        if (window_lead < 0) corrupt("an XOR-packed column reuses a window it never set");
        delta = reader.read(64 - window_lead - window_trail) << window_trail;
      } else {
        const int lead = static_cast<int>(reader.read(kLeadBits));
        int length = static_cast<int>(reader.read(kLengthBits));
        if (length == 0) length = 64;
        if (lead + length > 64) corrupt("an XOR-packed value is longer than 64 bits");
        const int trail = 64 - lead - length;
        delta = reader.read(length) << trail;
        window_lead = lead;
        window_trail = trail;
      }
    }
    previous ^= delta;
    values[i] = std::bit_cast<double>(previous);
  }
  if (reader.bytes_used() != payload.size()) corrupt("an XOR-packed column has trailing bytes");
}

}  // namespace

std::string encode_series(std::span<const double> values, std::size_t columns) {
  if (columns == 0 || values.size() % columns != 0) {
    throw StoreError("a series of " + std::to_string(values.size()) +
                     " numbers is not a table of " + std::to_string(columns) +
                     " columns; give rows x columns values, row-major");
  }
  const std::size_t rows = values.size() / columns;
  std::string out(kMagic);
  put_u64(out, columns, 4);
  put_u64(out, rows, 8);
  for (std::size_t column = 0; column < columns; ++column) {
    std::string packed = xor_column(values, column, columns);
    const bool raw = packed.size() > 8 * rows;
    if (raw) {
      packed.clear();
      for (std::size_t i = column; i < values.size(); i += columns) {
        put_u64(packed, std::bit_cast<std::uint64_t>(values[i]), 8);
      }
    }
    out.push_back(static_cast<char>(raw ? kRaw : kXor));
    put_u64(out, packed.size(), 8);
    out += packed;
  }
  return out;
}

std::vector<double> decode_series(std::string_view blob) {
  if (blob.substr(0, kMagic.size()) != kMagic) corrupt("it does not start with GDS\\x01");
  std::size_t at = kMagic.size();
  const std::uint64_t columns = get_u64(blob, at, 4, "the column count");
  const std::uint64_t rows = get_u64(blob, at, 8, "the row count");
  // Every value takes at least one bit, so a count the blob cannot hold is damage, caught
  // before it becomes an allocation.
  if (columns == 0 || columns > 8 * blob.size() || rows > 8 * blob.size() / columns) {
    corrupt("its header claims " + std::to_string(rows) + " rows of " + std::to_string(columns) +
            " columns in " + std::to_string(blob.size()) + " bytes");
  }
  std::vector<double> values(columns * rows);
  for (std::size_t column = 0; column < columns; ++column) {
    const std::uint64_t method = get_u64(blob, at, 1, "a column's method");
    const std::uint64_t size = get_u64(blob, at, 8, "a column's size");
    if (size > blob.size() - at) corrupt("a column runs past the end");
    const std::string_view payload = blob.substr(at, size);
    at += size;
    if (method == kRaw) {
      if (size != 8 * rows) corrupt("a raw column is not 8 bytes a row");
      std::size_t offset = 0;
      for (std::size_t i = column; i < values.size(); i += columns) {
        values[i] = std::bit_cast<double>(get_u64(payload, offset, 8, "a raw value"));
      }
    } else if (method == kXor) {
      unxor_column(payload, values, column, columns);
    } else {
      corrupt("a column has the unknown method " + std::to_string(method));
    }
  }
  if (at != blob.size()) corrupt("there are bytes after the last column");
  return values;
}

}  // namespace granudamp::results
