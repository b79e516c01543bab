#include "rheovane/daemon/run_journal.hpp"

#include <spdlog/fmt/fmt.h>

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace rheovane::daemon {
namespace {

// Record layout (little-endian, as the host): magic, kind, payload length, CRC-32 of the payload,
// then the payload.
constexpr std::array<char, 4> magic{'R', 'V', 'J', '1'};
constexpr std::uint32_t header_kind = 1, point_kind = 2;
struct Frame {
  std::array<char, 4> magic;
  std::uint32_t kind;
  std::uint64_t size;
  std::uint32_t crc;
};
constexpr std::size_t frame_bytes = 4 + 4 + 8 + 4;

std::array<std::uint32_t, 256> crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}

void put_frame(std::array<char, frame_bytes>& out, std::uint32_t kind, std::uint64_t size, std::uint32_t crc) {
  std::memcpy(out.data(), magic.data(), 4);
  std::memcpy(out.data() + 4, &kind, 4);
  std::memcpy(out.data() + 8, &size, 8);
  std::memcpy(out.data() + 16, &crc, 4);
}

std::optional<Frame> get_frame(const std::string& bytes, std::size_t at) {
  if (bytes.size() - at < frame_bytes) return std::nullopt;
  Frame f{};
  std::memcpy(f.magic.data(), bytes.data() + at, 4);
  std::memcpy(&f.kind, bytes.data() + at + 4, 4);
  std::memcpy(&f.size, bytes.data() + at + 8, 8);
  std::memcpy(&f.crc, bytes.data() + at + 16, 4);
  if (f.magic != magic) return std::nullopt;
  return f;
}

// The point payload: u64 length of the JSON text, the JSON (summary and array sizes), then the
// arrays in the order of `arrays` below.
struct PointArrays {
  std::vector<std::pair<const void*, std::size_t>> parts;
  json sizes = json::array();
};

template <typename T>
void add_array(PointArrays& a, const std::vector<T>& v) {
  a.parts.emplace_back(v.data(), v.size() * sizeof(T));
  a.sizes.push_back(v.size());
}

// Reads the arrays back in the same order; false when the sizes do not add up.
class PayloadReader {
 public:
  PayloadReader(const char* data, std::size_t size) : p_(data), left_(size) {}
  template <typename T>
  bool take(std::vector<T>& v, std::size_t n) {
    if (n > left_ / sizeof(T)) return false;
    v.resize(n);
    std::memcpy(v.data(), p_, n * sizeof(T));
    p_ += n * sizeof(T);
    left_ -= n * sizeof(T);
    return true;
  }
  bool take_text(std::string& s, std::size_t n) {
    if (n > left_) return false;
    s.assign(p_, n);
    p_ += n;
    left_ -= n;
    return true;
  }
  [[nodiscard]] std::size_t left() const { return left_; }

 private:
  const char* p_;
  std::size_t left_;
};

std::optional<PointResult> decode_point(const char* data, std::size_t size) {
  PayloadReader r(data, size);
  std::vector<std::uint64_t> len;
  std::string text;
  if (!r.take(len, 1) || !r.take_text(text, len[0])) return std::nullopt;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.contains("summary") || !j.contains("sizes") || j["sizes"].size() != 8) return std::nullopt;
  PointResult p;
  p.summary = point_record_from_json(j["summary"]);
  p.spectrum.segments = j.value("segments", std::size_t{0});
  const auto n = [&](int i) { return j["sizes"][i].get<std::size_t>(); };
  const bool ok = r.take(p.theta.t, n(0)) && r.take(p.theta.v, n(1)) && r.take(p.theta.valid, n(2)) &&
                  r.take(p.dz.t, n(3)) && r.take(p.dz.v, n(4)) && r.take(p.dz.valid, n(5)) &&
                  r.take(p.spectrum.frequency_hz, n(6)) && r.take(p.spectrum.power, n(7)) && r.left() == 0;
  if (!ok) return std::nullopt;
  return p;
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = crc_table();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

std::filesystem::path RunJournal::path_for(const std::filesystem::path& part) {
  std::filesystem::path p = part;
  return p.replace_extension(".journal");  // RUN.h5.part -> RUN.h5.journal
}

RunJournal::RunJournal(std::filesystem::path path, const RunRecord& run) : path_(std::move(path)) {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("cannot create the run journal " + path_.string() + ": " + std::strerror(errno));
  const std::string header = run_header_json(run).dump();
  write_record(header_kind, {{header.data(), header.size()}});
}

RunJournal::~RunJournal() {
  if (fd_ >= 0) ::close(fd_);
}

void RunJournal::write_record(std::uint32_t kind, const std::vector<std::pair<const void*, std::size_t>>& parts) {
  std::uint64_t size = 0;
  std::uint32_t crc = 0;
  for (const auto& [data, n] : parts) {
    size += n;
    crc = crc32(data, n, crc);
  }
  std::array<char, frame_bytes> frame{};
  put_frame(frame, kind, size, crc);
  std::vector<iovec> iov{{frame.data(), frame.size()}};
  for (const auto& [data, n] : parts)
    if (n > 0) iov.push_back({const_cast<void*>(data), n});
  // writev may write less than asked (a large record, a signal): carry on from where it stopped.
  std::size_t first = 0;
  while (first < iov.size()) {
    const ssize_t w = ::writev(fd_, iov.data() + first, static_cast<int>(std::min<std::size_t>(iov.size() - first, IOV_MAX)));
    if (w < 0 && errno == EINTR) continue;
    if (w < 0) throw std::runtime_error("run journal " + path_.string() + ": write: " + std::strerror(errno));
    auto done = static_cast<std::size_t>(w);
    while (first < iov.size() && done >= iov[first].iov_len) done -= iov[first++].iov_len;
    if (first < iov.size()) {
      iov[first].iov_base = static_cast<char*>(iov[first].iov_base) + done;
      iov[first].iov_len -= done;
    }
  }
  if (::fdatasync(fd_) != 0) throw std::runtime_error("run journal " + path_.string() + ": sync: " + std::strerror(errno));
}

void RunJournal::append(const PointResult& point) {
  PointArrays a;
  add_array(a, point.theta.t);
  add_array(a, point.theta.v);
  add_array(a, point.theta.valid);
  add_array(a, point.dz.t);
  add_array(a, point.dz.v);
  add_array(a, point.dz.valid);
  add_array(a, point.spectrum.frequency_hz);
  add_array(a, point.spectrum.power);
  const std::string text =
      json{{"summary", point_record_json(point.summary)}, {"sizes", a.sizes}, {"segments", point.spectrum.segments}}.dump();
  const std::uint64_t len = text.size();
  std::vector<std::pair<const void*, std::size_t>> parts{{&len, sizeof len}, {text.data(), text.size()}};
  parts.insert(parts.end(), a.parts.begin(), a.parts.end());
  write_record(point_kind, parts);
}

JournalContents read_journal(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read the run journal " + path.string());
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  JournalContents c;
  std::size_t at = 0;
  while (at < bytes.size()) {
    const auto f = get_frame(bytes, at);
    if (!f || f->size > bytes.size() - at - frame_bytes) break;
    const char* payload = bytes.data() + at + frame_bytes;
    if (crc32(payload, f->size) != f->crc) break;
    if (f->kind == header_kind && !c.run) {
      const json j = json::parse(std::string(payload, f->size), nullptr, false);
      if (j.is_discarded()) break;
      c.run = run_header_from_json(j);
    } else if (f->kind == point_kind && c.run) {
      std::optional<PointResult> p;
      try {
        p = decode_point(payload, f->size);
      } catch (const std::exception& e) {
        // A whole record (its CRC holds) that this version cannot read: not a tail cut short.
        throw std::runtime_error(
            fmt::format("the run journal {}, record {}: {}", path.string(), c.points.size() + 2, e.what()));
      }
      if (!p) break;
      c.points.push_back(std::move(*p));
    } else {
      break;
    }
    at += frame_bytes + f->size;
  }
  c.ignored_bytes = bytes.size() - at;
  return c;
}

}  // namespace rheovane::daemon
