// Bounded parsing of the Draco bitstream header, done before Draco itself sees
// untrusted bytes: Draco 1.5.5 trusts the counts it reads (a crafted metadata
// count or point count makes it loop for seconds or allocate gigabytes).
#include "core/mesh/draco_header.h"

#include <cstring>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "core/util/crc32.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

class Reader {
 public:
  explicit Reader(absl::string_view data) : data_(data) {}
  size_t remaining() const { return data_.size() - pos_; }
  size_t pos() const { return pos_; }

  bool U8(uint8_t* v) {
    if (remaining() < 1) return false;
    *v = static_cast<uint8_t>(data_[pos_++]);
    return true;
  }
  bool U16(uint16_t* v) { return Raw(v, 2); }
  bool U32(uint32_t* v) { return Raw(v, 4); }
  bool Skip(uint64_t n) {
    if (n > remaining()) return false;
    pos_ += static_cast<size_t>(n);
    return true;
  }
  // Draco's unsigned LEB128 varint, at most 5 bytes for 32 bits.
  bool Varint(uint32_t* v) {
    uint64_t result = 0;
    for (int shift = 0; shift < 35; shift += 7) {
      uint8_t b;
      if (!U8(&b)) return false;
      result |= static_cast<uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) {
        if (result > 0xffffffffull) return false;
        *v = static_cast<uint32_t>(result);
        return true;
      }
    }
    return false;
  }

 private:
  bool Raw(void* v, size_t n) {
    if (remaining() < n) return false;
    std::memcpy(v, data_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  absl::string_view data_;
  size_t pos_ = 0;
};

absl::Status Malformed(absl::string_view what) {
  return absl::InvalidArgumentError(
      absl::StrCat("malformed Draco data: ", what));
}

// Mirrors draco::MetadataDecoder::DecodeMetadata, with every count checked
// against the bytes left (each entry and sub-metadata needs at least 2 bytes).
bool SkipMetadata(Reader* r, int depth) {
  if (depth > kMaxMetadataDepth) return false;
  uint32_t num_entries;
  if (!r->Varint(&num_entries) || num_entries > r->remaining() / 2)
    return false;
  for (uint32_t i = 0; i < num_entries; ++i) {
    uint8_t name_len;
    uint32_t data_size;
    if (!r->U8(&name_len) || !r->Skip(name_len) || !r->Varint(&data_size) ||
        data_size == 0 || !r->Skip(data_size)) {
      return false;
    }
  }
  uint32_t num_sub;
  if (!r->Varint(&num_sub) || num_sub > r->remaining() / 2) return false;
  for (uint32_t i = 0; i < num_sub; ++i) {
    uint8_t name_len;
    if (!r->U8(&name_len) || !r->Skip(name_len)) return false;
    if (!SkipMetadata(r, depth + 1)) return false;
  }
  return true;
}

bool SkipGeometryMetadata(Reader* r) {
  uint32_t num_att;
  if (!r->Varint(&num_att) || num_att > r->remaining() / 3) return false;
  for (uint32_t i = 0; i < num_att; ++i) {
    uint32_t unique_id;
    if (!r->Varint(&unique_id) || !SkipMetadata(r, 1)) return false;
  }
  return SkipMetadata(r, 0);
}

// Checks the facetune trailer when `bytes` ends with one and records it in
// `info` (payload_bytes shrinks to the bytes before it).
absl::Status CheckTrailer(absl::string_view bytes, DracoHeaderInfo* info) {
  if (bytes.size() < kTrailerBytes ||
      std::memcmp(bytes.data() + bytes.size() - kTrailerBytes, kTrailerMagic,
                  4) != 0) {
    return absl::OkStatus();
  }
  const char* t = bytes.data() + bytes.size() - kTrailerBytes;
  uint32_t flags, payload, stored_crc;
  std::memcpy(&flags, t + 4, 4);
  std::memcpy(&payload, t + 8, 4);
  std::memcpy(&stored_crc, t + 12, 4);
  if (payload != bytes.size() - kTrailerBytes) {
    return absl::DataLossError(absl::StrCat(
        "Draco data is truncated or padded: the trailer records ", payload,
        " payload bytes, found ", bytes.size() - kTrailerBytes));
  }
  if (Crc32(bytes.data(), bytes.size() - 4) != stored_crc) {
    return absl::DataLossError(
        "Draco data is corrupt: checksum mismatch (bytes were altered in "
        "transit or storage)");
  }
  if (flags & ~kTrailerKnownFlags) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco trailer has unknown flags 0x", absl::Hex(flags),
                     " (written by a newer facetune?)"));
  }
  info->has_trailer = true;
  info->trailer_flags = flags;
  info->payload_bytes = payload;
  return absl::OkStatus();
}

// Reads the "DRACO" magic, the version, geometry type, method and flags into
// `info`; `bytes_empty` picks the error for a missing magic.
absl::Status ReadHeader(Reader* r, bool bytes_empty, DracoHeaderInfo* info) {
  char magic[5];
  for (char& c : magic) {
    uint8_t b;
    if (!r->U8(&b)) {
      return bytes_empty ? Malformed("empty buffer")
                         : Malformed("shorter than the Draco header");
    }
    c = static_cast<char>(b);
  }
  if (std::memcmp(magic, "DRACO", 5) != 0) {
    return Malformed("does not start with \"DRACO\" (not Draco data)");
  }
  uint8_t major, minor, encoder_type, method;
  uint16_t flags;
  if (!r->U8(&major) || !r->U8(&minor) || !r->U8(&encoder_type) ||
      !r->U8(&method) || !r->U16(&flags)) {
    return Malformed("truncated header");
  }
  info->version_major = major;
  info->version_minor = minor;
  info->method = method;
  info->has_metadata = (flags & 0x8000) != 0;
  if (encoder_type == 1) {
    info->is_mesh = true;
  } else if (encoder_type != 0) {
    return Malformed(absl::StrCat("unknown geometry type ", encoder_type));
  }
  // Draco 1.5 writes meshes as bitstream 2.2 and point clouds as 2.3; older
  // layouts differ and are not accepted from untrusted sources.
  if (major != 2 || minor < 2 || minor > 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("unsupported Draco bitstream version ", major, ".", minor,
                     " (facetune reads 2.2 and 2.3, written by Draco >= 1.4)"));
  }
  if (method > 1) {
    return Malformed(absl::StrCat("unknown encoding method ", method));
  }
  return absl::OkStatus();
}

// Reads the declared face and vertex counts that follow the header (and the
// metadata) into `info`.
absl::Status ReadDeclaredCounts(Reader* r, DracoHeaderInfo* info) {
  if (info->is_mesh && info->method == 0) {  // sequential mesh
    uint32_t num_faces, num_points;
    if (!r->Varint(&num_faces) || !r->Varint(&num_points)) {
      return Malformed("truncated connectivity header");
    }
    info->declared_faces = num_faces;
    info->declared_vertices = num_points;
  } else if (info->is_mesh) {  // edgebreaker
    uint8_t traversal;
    uint32_t num_vertices, num_faces;
    if (!r->U8(&traversal) || !r->Varint(&num_vertices) ||
        !r->Varint(&num_faces)) {
      return Malformed("truncated edgebreaker header");
    }
    if (traversal > 2) {
      return Malformed(
          absl::StrCat("unknown edgebreaker traversal ", traversal));
    }
    info->declared_faces = num_faces;
    info->declared_vertices = num_vertices;
  } else {  // point cloud, sequential or kd-tree: int32 point count
    uint32_t num_points;
    if (!r->U32(&num_points)) return Malformed("truncated point count");
    if (num_points > 0x7fffffffu) return Malformed("negative point count");
    info->declared_vertices = num_points;
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<DracoHeaderInfo> InspectDraco(absl::string_view bytes) {
  DracoHeaderInfo info;
  info.payload_bytes = static_cast<int64_t>(bytes.size());
  // The trailer, if present, must be intact.
  RETURN_IF_ERROR(CheckTrailer(bytes, &info));
  Reader r(bytes.substr(0, static_cast<size_t>(info.payload_bytes)));
  RETURN_IF_ERROR(ReadHeader(&r, bytes.empty(), &info));
  if (info.has_metadata && !SkipGeometryMetadata(&r)) {
    return Malformed("metadata is truncated or declares impossible counts");
  }
  RETURN_IF_ERROR(ReadDeclaredCounts(&r, &info));
  return info;
}

}  // namespace facetune
