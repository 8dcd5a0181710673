// Tokens file parsing, SHA-256 (OpenSSL's libcrypto) and random tokens.
#include "auth.hpp"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/rand.h>

#include <fstream>
#include <sstream>

namespace pitlane::server {

std::string_view role_name(Role role) {
  switch (role) {
    case Role::viewer: return "viewer";
    case Role::engineer: return "engineer";
    case Role::admin: return "admin";
  }
  return "viewer";
}

std::optional<Role> role_from_name(std::string_view name) {
  if (name == "viewer") return Role::viewer;
  if (name == "engineer") return Role::engineer;
  if (name == "admin") return Role::admin;
  return std::nullopt;
}

namespace {

std::string to_hex(const unsigned char* data, std::size_t n) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    out += kDigits[data[i] >> 4];
    out += kDigits[data[i] & 0xf];
  }
  return out;
}

bool is_hex64(std::string_view s) {
  if (s.size() != 64) return false;
  for (char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

}  // namespace

std::string sha256_hex(std::string_view data) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(data.data(), data.size(), digest, &n, EVP_sha256(), nullptr);
  return to_hex(digest, n);
}

Result<std::string> random_token() {
  unsigned char bytes[32];
  if (RAND_bytes(bytes, sizeof bytes) != 1) return fail("no_randomness", "the system's random generator failed");
  return to_hex(bytes, sizeof bytes);
}

std::string token_line(std::string_view name, Role role, std::string_view token) {
  return std::string(name) + " " + std::string(role_name(role)) + " sha256:" + sha256_hex(token);
}

Result<TokenTable> TokenTable::parse(std::string_view text, const std::string& source) {
  TokenTable table;
  std::vector<Issue> issues;
  std::istringstream in{std::string(text)};
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream fields(line);
    std::string name, role, hash, extra;
    fields >> name >> role >> hash >> extra;
    const std::string where = source + ":" + std::to_string(n);
    auto r = role_from_name(role);
    if (hash.rfind("sha256:", 0) == 0) hash = hash.substr(7);
    if (name.empty() || !r || !is_hex64(hash) || !extra.empty()) {
      issues.push_back({where, "expected \"NAME ROLE sha256:HEX\" (ROLE viewer, engineer or admin; HEX 64 lower-case "
                               "digits, as pitlane-server --new-token writes it)"});
      continue;
    }
    table.entries_.push_back({name, *r, hash});
  }
  if (!issues.empty()) return fail("invalid_tokens_file", source + " has " + std::to_string(issues.size()) + " bad line(s)", issues);
  if (table.entries_.empty())
    return fail("invalid_tokens_file", source + " has no tokens: nobody could use the server");
  return table;
}

Result<TokenTable> TokenTable::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail("invalid_tokens_file", "cannot read the tokens file '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return parse(s.str(), path);
}

const TokenEntry* TokenTable::find(std::string_view token) const {
  if (token.empty()) return nullptr;
  const std::string hash = sha256_hex(token);
  const TokenEntry* found = nullptr;
  // Compare with every entry, in constant time each: the time taken says nothing about the hashes.
  for (const auto& e : entries_)
    if (CRYPTO_memcmp(e.sha256_hex.data(), hash.data(), hash.size()) == 0) found = &e;
  return found;
}

}  // namespace pitlane::server
