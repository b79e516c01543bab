// Bearer tokens: generation (OpenSSL RAND_bytes), hashing (SHA-256), the tokens file (one
// "name role sha256-hex" line per token, mode 0600) and the constant-time lookup.
#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "rheovane/daemon/auth.hpp"

namespace rheovane::daemon {
namespace {

namespace fs = std::filesystem;

std::string to_hex(const unsigned char* data, std::size_t size) {
  static constexpr char digits[] = "0123456789abcdef";
  std::string out;
  out.reserve(size * 2);
  for (std::size_t i = 0; i < size; ++i) {
    out += digits[data[i] >> 4];
    out += digits[data[i] & 0x0f];
  }
  return out;
}

bool valid_name(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
                    c == '.' || c == '@';
    if (!ok) return false;
  }
  return true;
}

void check_name(const std::string& name) {
  if (!valid_name(name)) {
    throw AuthError(fmt::format("invalid token name '{}': use 1 to 64 letters, digits, '_', '-', '.' or '@'", name));
  }
}

// A tokens file readable by anyone but its owner is refused: the hashes would let them mount an
// offline guess, and a world-writable file would let them add their own token.
void check_private(const fs::path& file) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) return;
  if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    throw AuthError(fmt::format("tokens file '{}' has mode {:03o}: group and others must have no access; run "
                                "'chmod 600 {}'",
                                file.string(), st.st_mode & 0777, file.string()));
  }
}

TokenRecord parse_line(const std::string& line, const fs::path& file, int number) {
  std::istringstream in(line);
  TokenRecord record;
  std::string role, extra;
  in >> record.name >> role >> record.sha256_hex >> extra;
  const auto parsed_role = parse_role(role);
  const bool hex_ok = record.sha256_hex.size() == 64 &&
                      record.sha256_hex.find_first_not_of("0123456789abcdef") == std::string::npos;
  if (!valid_name(record.name) || !parsed_role || !hex_ok || !extra.empty()) {
    throw AuthError(fmt::format("{}:{}: expected 'NAME ROLE SHA256-HEX' (role observer, operator or admin); "
                                "manage this file with 'rheovaned token add|revoke'",
                                file.string(), number));
  }
  record.role = *parsed_role;
  return record;
}

}  // namespace

std::string_view role_name(Role role) {
  switch (role) {
    case Role::observer: return "observer";
    case Role::operator_: return "operator";
    case Role::admin: return "admin";
    case Role::none: break;
  }
  return "";
}

std::optional<Role> parse_role(std::string_view text) {
  if (text == "observer") return Role::observer;
  if (text == "operator") return Role::operator_;
  if (text == "admin") return Role::admin;
  return std::nullopt;
}

std::string sha256_hex(std::string_view data) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int size = 0;
  if (EVP_Digest(data.data(), data.size(), digest.data(), &size, EVP_sha256(), nullptr) != 1) {
    throw AuthError("SHA-256 failed in OpenSSL (EVP_Digest)");
  }
  return to_hex(digest.data(), size);
}

std::string new_token() {
  std::array<unsigned char, 32> bytes{};
  if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1) {
    throw AuthError("OpenSSL could not produce random bytes for a token (RAND_bytes failed)");
  }
  return "rv1_" + to_hex(bytes.data(), bytes.size());
}

std::vector<TokenRecord> read_tokens_file(const fs::path& file) {
  check_private(file);
  std::ifstream in(file);
  if (!in) throw AuthError(fmt::format("cannot read tokens file '{}': {}", file.string(), std::strerror(errno)));
  std::vector<TokenRecord> tokens;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line.front() == '#') continue;
    tokens.push_back(parse_line(line, file, number));
  }
  return tokens;
}

void write_tokens_file(const fs::path& file, const std::vector<TokenRecord>& tokens) {
  if (file.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
  }
  std::string text = "# rheovaned tokens: NAME ROLE SHA256-HEX (hashes only; edit with 'rheovaned token')\n";
  for (const auto& t : tokens) text += fmt::format("{} {} {}\n", t.name, role_name(t.role), t.sha256_hex);
  const fs::path temporary = file.string() + ".tmp";
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) throw AuthError(fmt::format("cannot write '{}': {}", temporary.string(), std::strerror(errno)));
  const bool written = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!written || ::rename(temporary.c_str(), file.c_str()) != 0) {
    ::unlink(temporary.c_str());
    throw AuthError(fmt::format("cannot write tokens file '{}': {}", file.string(), std::strerror(errno)));
  }
}

void write_private_token_file(const fs::path& file, const std::string& token) {
  if (file.has_parent_path() && !fs::exists(file.parent_path())) {
    fs::create_directories(file.parent_path());
    fs::permissions(file.parent_path(), fs::perms::owner_all, fs::perm_options::replace);
  }
  ::unlink(file.c_str());  // a file left by someone else must not keep its owner or mode
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    throw AuthError(fmt::format("cannot write the token file '{}': {}; choose another with --token-file", file.string(),
                                std::strerror(errno)));
  }
  const std::string line = token + "\n";
  const bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  ::close(fd);
  if (!written) throw AuthError(fmt::format("cannot write the token file '{}'", file.string()));
}

TokenStore::TokenStore(fs::path file) : file_(std::move(file)) {
  const std::lock_guard lock(mutex_);
  reload_if_changed();
}

void TokenStore::reload_if_changed() const {
  if (file_.empty()) return;
  std::error_code ec;
  const auto mtime = fs::last_write_time(file_, ec);
  if (ec) {  // no file (yet): no file tokens
    from_file_.clear();
    loaded_size_ = 0;
    loaded_mtime_ = {};
    return;
  }
  const auto size = fs::file_size(file_, ec);
  if (mtime == loaded_mtime_ && size == loaded_size_ && !from_file_.empty()) return;
  from_file_ = read_tokens_file(file_);
  loaded_mtime_ = mtime;
  loaded_size_ = size;
}

void TokenStore::save() const {
  if (file_.empty()) throw AuthError("no tokens file is configured: set [auth] tokens_file in the config");
  write_tokens_file(file_, from_file_);
  std::error_code ec;
  loaded_mtime_ = fs::last_write_time(file_, ec);
  loaded_size_ = fs::file_size(file_, ec);
}

std::string TokenStore::add(const std::string& name, Role role) {
  check_name(name);
  if (role == Role::none) throw AuthError("a token needs a role: observer, operator or admin");
  const std::lock_guard lock(mutex_);
  reload_if_changed();
  const auto taken = [&](const TokenRecord& t) { return t.name == name; };
  if (std::any_of(from_file_.begin(), from_file_.end(), taken) || std::any_of(in_memory_.begin(), in_memory_.end(), taken)) {
    throw AuthError(fmt::format("a token named '{}' exists already: revoke it first or choose another name", name));
  }
  std::string token = new_token();
  from_file_.push_back({name, role, sha256_hex(token)});
  try {
    save();
  } catch (...) {
    from_file_.pop_back();
    throw;
  }
  return token;
}

std::string TokenStore::add_ephemeral(const std::string& name, Role role) {
  check_name(name);
  const std::lock_guard lock(mutex_);
  std::erase_if(in_memory_, [&](const TokenRecord& t) { return t.name == name; });
  std::string token = new_token();
  in_memory_.push_back({name, role, sha256_hex(token)});
  return token;
}

bool TokenStore::revoke(const std::string& name) {
  const std::lock_guard lock(mutex_);
  reload_if_changed();
  const auto named = [&](const TokenRecord& t) { return t.name == name; };
  const bool in_memory = std::erase_if(in_memory_, named) > 0;
  const bool in_file = std::erase_if(from_file_, named) > 0;
  if (in_file) save();
  return in_memory || in_file;
}

std::vector<TokenRecord> TokenStore::list() const {
  const std::lock_guard lock(mutex_);
  reload_if_changed();
  std::vector<TokenRecord> all = in_memory_;
  all.insert(all.end(), from_file_.begin(), from_file_.end());
  return all;
}

std::optional<Identity> TokenStore::authenticate(std::string_view token) const {
  if (token.empty()) return std::nullopt;
  const std::string presented = sha256_hex(token);
  const std::lock_guard lock(mutex_);
  try {
    reload_if_changed();
  } catch (const AuthError&) {
    from_file_.clear();  // a file made unreadable or public since start: its tokens stop working
  }
  // Every row is compared, whatever matched, so the time taken says nothing about the hashes.
  std::optional<Identity> found;
  const auto compare = [&](const TokenRecord& t) {
    if (CRYPTO_memcmp(t.sha256_hex.data(), presented.data(), presented.size()) == 0) found = Identity{t.name, t.role};
  };
  std::for_each(in_memory_.begin(), in_memory_.end(), compare);
  std::for_each(from_file_.begin(), from_file_.end(), compare);
  return found;
}

}  // namespace rheovane::daemon
