#include "mapstore/patch_blob.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/common/crc32.h"

namespace dub4::mapstore {
namespace {

// Values are copied in host order, which is little-endian on every target we build for.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "patch blobs are little-endian");

constexpr std::uint16_t kVersion = 1;
constexpr std::size_t kHeader = 12, kTrailer = 4;

std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
float get_f32(const std::uint8_t* p) {
  float v;
  std::memcpy(&v, p, 4);
  return v;
}

}  // namespace

const char* patch_landmark_fault(const PatchLandmark& l) {
  const PatchDetector& d = l.detector;
  if (d.cells_w == 0 || d.cells_h == 0) return "a patch detector without cells";
  if (int(d.cells_w) * int(d.cells_h) > kPatchMaxCells) return "a patch detector larger than 256 cells";
  if (!l.X.allFinite()) return "a patch landmark position that is not finite";
  if (l.X.w() == 0 && l.X.head<3>().isZero(0)) return "a patch landmark at infinity without a direction";
  if (!std::isfinite(d.scale) || !std::isfinite(d.bias)) return "a patch detector scale or bias that is not finite";
  return nullptr;
}

std::size_t encode_patch_entry(const PatchLandmark& l, std::uint8_t* out) {
  const PatchDetector& d = l.detector;
  std::memcpy(out, l.X.data(), 16);
  out[16] = d.cells_w, out[17] = d.cells_h, out[18] = 0, out[19] = 0;
  std::memcpy(out + 20, &d.scale, 4);
  std::memcpy(out + 24, &d.bias, 4);
  const std::size_t n = std::size_t(d.weight_count());
  std::memcpy(out + kPatchEntryFixedBytes, d.w.data(), n);
  return kPatchEntryFixedBytes + n;
}

std::size_t patch_entry_size(const std::uint8_t* p, std::size_t avail, const char*& why) {
  if (avail < kPatchEntryFixedBytes) return why = "patch entry cut short", 0;
  const int cells = int(p[16]) * int(p[17]);
  if (cells == 0 || cells > kPatchMaxCells) return why = "patch entry: bad cell counts", 0;
  if (p[18] != 0 || p[19] != 0) return why = "patch entry: reserved bytes set", 0;
  const std::size_t size = patch_entry_bytes(cells);
  if (avail < size) return why = "patch entry cut short", 0;
  return size;
}

std::size_t decode_patch_entry(const std::uint8_t* p, std::size_t avail, PatchLandmark& out, const char*& why) {
  const std::size_t size = patch_entry_size(p, avail, why);
  if (size == 0) return 0;
  for (int i = 0; i < 4; ++i) out.X[i] = get_f32(p + 4 * i);
  PatchDetector& d = out.detector;
  d.cells_w = p[16], d.cells_h = p[17];
  d.scale = get_f32(p + 20);
  d.bias = get_f32(p + 24);
  const std::size_t n = size - kPatchEntryFixedBytes;
  std::memcpy(d.w.data(), p + kPatchEntryFixedBytes, n);
  std::fill(d.w.begin() + long(n), d.w.end(), std::int8_t(0));
  if (const char* fault = patch_landmark_fault(out)) return why = fault, 0;
  return size;
}

std::string encode_patch_bank(const std::vector<PatchLandmark>& bank, std::vector<std::uint8_t>& blob) {
  blob.clear();
  std::size_t size = kHeader + kTrailer;
  for (std::size_t k = 0; k < bank.size(); ++k) {
    if (const char* fault = patch_landmark_fault(bank[k])) return "patch landmark " + std::to_string(k) + ": " + fault;
    size += patch_entry_bytes(bank[k].detector.weight_count() / kAcfChannels);
  }
  if (bank.size() > 0xFFFFFFFFu) return "patch bank too large";
  blob.resize(size);
  std::uint8_t* b = blob.data();
  const std::uint8_t head[8] = {'D', 'P', 'T', 'C', std::uint8_t(kVersion & 0xFF), std::uint8_t(kVersion >> 8), 0, 0};
  b = std::copy(head, head + 8, b);
  const std::uint32_t count = std::uint32_t(bank.size());
  std::memcpy(b, &count, 4);
  b += 4;
  for (const PatchLandmark& l : bank) b += encode_patch_entry(l, b);
  const std::uint32_t crc = crc32(blob.data(), size - kTrailer);
  std::memcpy(b, &crc, 4);
  return "";
}

std::string decode_patch_bank(const std::uint8_t* p, std::size_t size, std::vector<PatchLandmark>& out) {
  out.clear();
  if (size < kHeader + kTrailer) return "patch blob too short";
  if (std::memcmp(p, "DPTC", 4) != 0) return "patch blob: bad magic";
  const unsigned version = unsigned(p[4]) | unsigned(p[5]) << 8;
  if (version != kVersion) return "patch blob: unsupported version " + std::to_string(version);
  if (p[6] != 0 || p[7] != 0) return "patch blob: reserved bytes set";
  const std::uint32_t count = get_u32(p + 8);
  const std::string mismatch = "patch blob: size " + std::to_string(size) + " does not match " + std::to_string(count) + " detectors";
  if ((size - kHeader - kTrailer) / (kPatchEntryFixedBytes + kAcfChannels) < count) return mismatch;
  if (crc32(p, size - kTrailer) != get_u32(p + size - kTrailer)) return "patch blob: checksum mismatch";
  out.resize(count);
  const std::uint8_t* q = p + kHeader;
  const std::uint8_t* end = p + size - kTrailer;
  for (std::uint32_t k = 0; k < count; ++k) {
    const char* why = "";
    const std::size_t n = decode_patch_entry(q, std::size_t(end - q), out[k], why);
    if (n == 0) {
      out.clear();
      return "patch blob: detector " + std::to_string(k) + ": " + why;
    }
    q += n;
  }
  if (q != end) {
    out.clear();
    return mismatch;
  }
  return "";
}

}  // namespace dub4::mapstore
