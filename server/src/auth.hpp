// Access control: bearer tokens with roles, kept in a file as SHA-256 hashes (never in plain text).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pitlane/solver/error.hpp"

namespace pitlane::server {

// Each role can do what the ones before it can.
enum class Role { viewer = 1, engineer = 2, admin = 3 };
std::string_view role_name(Role role);
std::optional<Role> role_from_name(std::string_view name);

struct TokenEntry {
  std::string name;
  Role role = Role::viewer;
  std::string sha256_hex;  // lower-case hex of SHA-256(token)
};

// The tokens file: one token a line, "NAME ROLE sha256:HEX"; blank lines and lines starting with
// '#' are ignored. Errors: "invalid_tokens_file" with the line of each problem.
class TokenTable {
 public:
  static Result<TokenTable> load(const std::string& path);
  static Result<TokenTable> parse(std::string_view text, const std::string& source = "tokens");
  // The entry of a presented token (constant-time comparison of the hashes), if any.
  const TokenEntry* find(std::string_view token) const;
  std::size_t size() const { return entries_.size(); }

 private:
  std::vector<TokenEntry> entries_;
};

std::string sha256_hex(std::string_view data);
// A fresh random token: 32 bytes from the OS's generator, as 64 hex digits.
Result<std::string> random_token();
// The line of the tokens file for a token.
std::string token_line(std::string_view name, Role role, std::string_view token);

}  // namespace pitlane::server
