#include "core/topology/serialize.h"

#include <cstring>
#include <exception>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/mesh/validate.h"
#include "core/util/crc32.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

constexpr char kHierarchyMagic[8] = {'F', 'T', 'H', 'I', 'E', 'R', 0, 1};
constexpr char kSpiralsMagic[8] = {'F', 'T', 'S', 'P', 'I', 'R', 0, 1};
constexpr size_t kHeaderBytes = 8 + 4 + 4 + 8;
constexpr size_t kTrailerBytes = 4;

class Writer {
 public:
  void U32(uint32_t v) { Le(v, 4); }
  void U64(uint64_t v) { Le(v, 8); }
  void I32(int32_t v) { U32(static_cast<uint32_t>(v)); }
  void I64(int64_t v) { U64(static_cast<uint64_t>(v)); }
  void F32(float v) {
    uint32_t bits = 0;
    std::memcpy(&bits, &v, 4);
    U32(bits);
  }
  void Raw(const char* p, size_t n) { out_.append(p, n); }
  void Mesh_(const Mesh& m) {
    U64(static_cast<uint64_t>(m.num_vertices()));
    U64(static_cast<uint64_t>(m.num_faces()));
    for (int64_t i = 0; i < m.positions.size(); ++i) F32(m.positions.data()[i]);
    for (int64_t i = 0; i < m.triangles.size(); ++i) I32(m.triangles.data()[i]);
  }
  void Op(const SparseOp& op) {
    I64(op.out);
    I64(op.in);
    U64(op.values.size());
    for (int64_t r : op.rows) I64(r);
    for (int64_t c : op.cols) I64(c);
    for (float v : op.values) F32(v);
  }
  std::string& bytes() { return out_; }

 private:
  void Le(uint64_t v, int n) {
    for (int k = 0; k < n; ++k) out_.push_back(static_cast<char>(v >> (8 * k)));
  }
  std::string out_;
};

class Reader {
 public:
  explicit Reader(absl::string_view data) : data_(data) {}

  absl::Status U32(uint32_t* v) {
    uint64_t x = 0;
    RETURN_IF_ERROR(Le(4, &x));
    *v = static_cast<uint32_t>(x);
    return absl::OkStatus();
  }
  absl::Status U64(uint64_t* v) { return Le(8, v); }
  absl::Status I32(int32_t* v) {
    uint32_t x = 0;
    RETURN_IF_ERROR(U32(&x));
    *v = static_cast<int32_t>(x);
    return absl::OkStatus();
  }
  absl::Status I64(int64_t* v) {
    uint64_t x = 0;
    RETURN_IF_ERROR(U64(&x));
    *v = static_cast<int64_t>(x);
    return absl::OkStatus();
  }
  absl::Status F32(float* v) {
    uint32_t bits = 0;
    RETURN_IF_ERROR(U32(&bits));
    std::memcpy(v, &bits, 4);
    return absl::OkStatus();
  }
  // A count of elements of `elem_bytes` each that must fit in what is left.
  absl::Status Count(size_t elem_bytes, const char* what, uint64_t* n) {
    RETURN_IF_ERROR(U64(n));
    if (*n > Remaining() / elem_bytes) {
      return absl::DataLossError(absl::StrCat(
          "truncated: ", what, " count ", *n, " needs ", elem_bytes,
          " bytes each, only ", Remaining(), " bytes left"));
    }
    return absl::OkStatus();
  }
  absl::Status Mesh_(Mesh* m) {
    uint64_t v_count = 0, f_count = 0;
    RETURN_IF_ERROR(Count(12, "vertex", &v_count));
    RETURN_IF_ERROR(U64(&f_count));
    if (f_count > (Remaining() - 12 * v_count) / 12) {
      return absl::DataLossError(
          absl::StrCat("truncated: face count ", f_count, " exceeds the data"));
    }
    m->positions.resize(static_cast<int64_t>(v_count), 3);
    m->triangles.resize(static_cast<int64_t>(f_count), 3);
    for (int64_t i = 0; i < m->positions.size(); ++i) {
      RETURN_IF_ERROR(F32(&m->positions.data()[i]));
    }
    for (int64_t i = 0; i < m->triangles.size(); ++i) {
      RETURN_IF_ERROR(I32(&m->triangles.data()[i]));
    }
    return absl::OkStatus();
  }
  absl::Status Op(SparseOp* op) {
    RETURN_IF_ERROR(I64(&op->out));
    RETURN_IF_ERROR(I64(&op->in));
    uint64_t nnz = 0;
    RETURN_IF_ERROR(Count(8 + 8 + 4, "operator entry", &nnz));
    op->rows.resize(nnz);
    op->cols.resize(nnz);
    op->values.resize(nnz);
    for (auto& r : op->rows) RETURN_IF_ERROR(I64(&r));
    for (auto& c : op->cols) RETURN_IF_ERROR(I64(&c));
    for (auto& v : op->values) RETURN_IF_ERROR(F32(&v));
    return ValidateSparseOp(*op);
  }
  size_t Remaining() const { return data_.size() - pos_; }

 private:
  absl::Status Le(int n, uint64_t* v) {
    if (Remaining() < static_cast<size_t>(n)) {
      return absl::DataLossError(
          absl::StrCat("truncated at payload byte ", pos_));
    }
    uint64_t x = 0;
    for (int k = 0; k < n; ++k) {
      x |= static_cast<uint64_t>(static_cast<unsigned char>(data_[pos_ + k]))
           << (8 * k);
    }
    pos_ += n;
    *v = x;
    return absl::OkStatus();
  }
  absl::string_view data_;
  size_t pos_ = 0;
};

std::string Frame(const char (&magic)[8], std::string payload) {
  Writer w;
  w.Raw(magic, 8);
  w.U32(kTopologyFormatVersion);
  w.U32(0);
  w.U64(payload.size());
  w.Raw(payload.data(), payload.size());
  w.U32(Crc32(w.bytes().data(), w.bytes().size()));
  return std::move(w.bytes());
}

// Checks the frame and returns the payload.
absl::StatusOr<absl::string_view> Unframe(const char (&magic)[8],
                                          const char* what,
                                          absl::string_view bytes) {
  if (bytes.size() < kHeaderBytes + kTrailerBytes) {
    return absl::DataLossError(absl::StrCat("truncated ", what, ": ",
                                            bytes.size(),
                                            " bytes, the header and CRC "
                                            "alone take ",
                                            kHeaderBytes + kTrailerBytes));
  }
  if (std::memcmp(bytes.data(), magic, 8) != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("not a facetune ", what, " (bad magic)"));
  }
  Reader header(bytes.substr(8, kHeaderBytes - 8));
  uint32_t version = 0, reserved = 0;
  uint64_t size = 0;
  RETURN_IF_ERROR(header.U32(&version));
  RETURN_IF_ERROR(header.U32(&reserved));
  RETURN_IF_ERROR(header.U64(&size));
  if (version != kTopologyFormatVersion) {
    return absl::InvalidArgumentError(
        absl::StrCat("unsupported ", what, " format version ", version,
                     " (this build reads ", kTopologyFormatVersion, ")"));
  }
  const size_t have = bytes.size() - kHeaderBytes - kTrailerBytes;
  if (size != have) {
    return absl::DataLossError(
        absl::StrCat(what, " header says ", size, " payload bytes, found ",
                     have, size > have ? " (truncated)" : " (trailing bytes)"));
  }
  Reader trailer(bytes.substr(bytes.size() - kTrailerBytes));
  uint32_t stored_crc = 0;
  RETURN_IF_ERROR(trailer.U32(&stored_crc));
  const uint32_t crc = Crc32(bytes.data(), bytes.size() - kTrailerBytes);
  if (crc != stored_crc) {
    return absl::DataLossError(absl::StrCat(what, " CRC-32 mismatch (stored ",
                                            stored_crc, ", computed ", crc,
                                            "): the bytes are corrupt"));
  }
  return bytes.substr(kHeaderBytes, have);
}

absl::Status CheckMesh(const Mesh& m, const std::string& what) {
  const absl::Status s = ValidateMesh(m);
  if (!s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": ", s.message()));
  }
  return absl::OkStatus();
}

absl::Status CheckLevel(const HierarchyLevel& level, const Mesh& fine,
                        size_t l) {
  const int64_t fine_count = fine.num_vertices();
  const std::string where = absl::StrCat("hierarchy level ", l + 1);
  RETURN_IF_ERROR(CheckMesh(level.mesh, where + " mesh"));
  const int64_t coarse = level.mesh.num_vertices();
  if (static_cast<int64_t>(level.kept.size()) != coarse) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": ", level.kept.size(), " kept indices for ",
                     coarse, " vertices"));
  }
  for (int32_t k : level.kept) {
    if (k < 0 || k >= fine_count) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ": kept index ", k, " outside [0, ", fine_count, ")"));
    }
  }
  const int64_t fine_faces = fine.num_faces();
  if (static_cast<int64_t>(level.face_origin.size()) !=
      level.mesh.num_faces()) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": ", level.face_origin.size(),
                     " face origins for ", level.mesh.num_faces(), " faces"));
  }
  for (int32_t k : level.face_origin) {
    if (k < 0 || k >= fine_faces) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ": face origin ", k, " outside [0, ", fine_faces, ")"));
    }
  }
  if (level.down.out != coarse || level.down.in != fine_count ||
      level.up.out != fine_count || level.up.in != coarse) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": operator shapes down (", level.down.out, ", ", level.down.in,
        ") and up (", level.up.out, ", ", level.up.in, ") do not match ",
        fine_count, " -> ", coarse, " vertices"));
  }
  return absl::OkStatus();
}

absl::StatusOr<MeshHierarchy> ParseHierarchy(absl::string_view payload) {
  Reader r(payload);
  MeshHierarchy h;
  uint32_t levels = 0;
  RETURN_IF_ERROR(r.I32(&h.factor));
  RETURN_IF_ERROR(r.U32(&levels));
  if (h.factor < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("hierarchy factor ", h.factor, " < 1"));
  }
  RETURN_IF_ERROR(r.Mesh_(&h.input));
  RETURN_IF_ERROR(CheckMesh(h.input, "hierarchy input mesh"));
  // Each level takes at least 16 + 2 * 8 + 2 * 24 bytes.
  if (levels > r.Remaining() / 80) {
    return absl::DataLossError(
        absl::StrCat("truncated: ", levels, " hierarchy levels announced"));
  }
  for (uint32_t l = 0; l < levels; ++l) {
    HierarchyLevel level;
    RETURN_IF_ERROR(r.Mesh_(&level.mesh));
    uint64_t n = 0;
    RETURN_IF_ERROR(r.Count(4, "kept index", &n));
    level.kept.resize(n);
    for (auto& k : level.kept) RETURN_IF_ERROR(r.I32(&k));
    RETURN_IF_ERROR(r.Count(4, "face origin", &n));
    level.face_origin.resize(n);
    for (auto& k : level.face_origin) RETURN_IF_ERROR(r.I32(&k));
    RETURN_IF_ERROR(r.Op(&level.down));
    RETURN_IF_ERROR(r.Op(&level.up));
    RETURN_IF_ERROR(CheckLevel(level, h.MeshAt(l), l));
    h.levels.push_back(std::move(level));
  }
  if (r.Remaining() != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("hierarchy payload has ", r.Remaining(), " unread bytes"));
  }
  return h;
}

absl::StatusOr<Spirals> ParseSpirals(absl::string_view payload) {
  Reader r(payload);
  Spirals s;
  RETURN_IF_ERROR(r.I32(&s.length));
  RETURN_IF_ERROR(r.I32(&s.dilation));
  uint64_t v_count = 0, l_count = 0;
  RETURN_IF_ERROR(r.U64(&v_count));
  RETURN_IF_ERROR(r.U64(&l_count));
  if (s.length < 1 || s.dilation < 1 ||
      l_count != static_cast<uint64_t>(s.length)) {
    return absl::InvalidArgumentError(absl::StrCat("spirals: length ", s.length,
                                                   ", dilation ", s.dilation,
                                                   ", ", l_count, " columns"));
  }
  if (v_count > r.Remaining() / 4 / l_count ||
      v_count * l_count * 4 != r.Remaining()) {
    return absl::DataLossError(absl::StrCat(
        "spirals: ", v_count, " x ", l_count, " indices do not match the ",
        r.Remaining(), " payload bytes left"));
  }
  s.indices.resize(static_cast<int64_t>(v_count),
                   static_cast<int64_t>(l_count));
  for (int64_t i = 0; i < s.indices.size(); ++i) {
    int32_t& x = s.indices.data()[i];
    RETURN_IF_ERROR(r.I32(&x));
    if (x < 0 || static_cast<uint64_t>(x) >= v_count) {
      return absl::InvalidArgumentError(
          absl::StrCat("spirals: index ", x, " at entry ", i, " outside [0, ",
                       v_count, ")"));
    }
  }
  return s;
}

}  // namespace

std::string SerializeHierarchy(const MeshHierarchy& h) {
  Writer w;
  w.I32(h.factor);
  w.U32(static_cast<uint32_t>(h.levels.size()));
  w.Mesh_(h.input);
  for (const HierarchyLevel& level : h.levels) {
    w.Mesh_(level.mesh);
    w.U64(level.kept.size());
    for (int32_t k : level.kept) w.I32(k);
    w.U64(level.face_origin.size());
    for (int32_t k : level.face_origin) w.I32(k);
    w.Op(level.down);
    w.Op(level.up);
  }
  return Frame(kHierarchyMagic, std::move(w.bytes()));
}

absl::StatusOr<MeshHierarchy> DeserializeHierarchy(absl::string_view bytes) {
  ASSIGN_OR_RETURN(absl::string_view payload,
                   Unframe(kHierarchyMagic, "hierarchy", bytes));
  try {
    return ParseHierarchy(payload);
  } catch (const std::exception& e) {  // allocation failure
    return absl::ResourceExhaustedError(
        absl::StrCat("loading a hierarchy: ", e.what()));
  }
}

std::string SerializeSpirals(const Spirals& s) {
  Writer w;
  w.I32(s.length);
  w.I32(s.dilation);
  w.U64(static_cast<uint64_t>(s.indices.rows()));
  w.U64(static_cast<uint64_t>(s.indices.cols()));
  for (int64_t i = 0; i < s.indices.size(); ++i) w.I32(s.indices.data()[i]);
  return Frame(kSpiralsMagic, std::move(w.bytes()));
}

absl::StatusOr<Spirals> DeserializeSpirals(absl::string_view bytes) {
  ASSIGN_OR_RETURN(absl::string_view payload,
                   Unframe(kSpiralsMagic, "spirals", bytes));
  try {
    return ParseSpirals(payload);
  } catch (const std::exception& e) {  // allocation failure
    return absl::ResourceExhaustedError(
        absl::StrCat("loading spirals: ", e.what()));
  }
}

}  // namespace facetune
