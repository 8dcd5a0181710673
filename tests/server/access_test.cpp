// Access control end to end: bearer tokens with roles viewer, engineer, admin; 401 and 403; the
// tokens file format and its hashes.
#include "server_support.hpp"

namespace pitlane::test {
namespace {

const std::string kViewer = "viewer-token-0123456789abcdef";
const std::string kEngineer = "engineer-token-0123456789abcdef";
const std::string kAdmin = "admin-token-0123456789abcdef";

std::shared_ptr<const server::TokenTable> tokens() {
  const std::string text = "# pit lane tokens\n\n" + server::token_line("vic", server::Role::viewer, kViewer) + "\n" +
                           server::token_line("eng", server::Role::engineer, kEngineer) + "\n" +
                           server::token_line("ada", server::Role::admin, kAdmin) + "\n";
  auto t = server::TokenTable::parse(text);
  EXPECT_TRUE(t.has_value()) << (t ? "" : t.error().message);
  return std::make_shared<const server::TokenTable>(std::move(*t));
}

class Access : public ::testing::Test {
 protected:
  Access() : server_(dir_.file("team.db"), tokens()) {}
  Client as(const std::string& token) { return Client(server_.port(), token); }
  TempDir dir_;
  TestServer server_;
};

const api::json kTrim = {{"vehicle_id", 1}, {"conditions", {{{"speed", 30}}}}};

TEST_F(Access, MissingOrWrongTokensAre401) {
  auto none = as("").get("/vehicles");
  EXPECT_EQ(none.status, 401) << none;
  EXPECT_EQ(none.code(), "unauthorized");
  EXPECT_EQ(none.header("WWW-Authenticate"), "Bearer realm=\"pitlane\"");
  EXPECT_EQ(as("not-a-token").get("/vehicles").status, 401);
  EXPECT_EQ(as("").send("GET", "/vehicles", "", "", {{"Authorization", "Basic " + kAdmin}}).status, 401);
  EXPECT_EQ(as("").post("/trim", kTrim).status, 401);
  // Health, version and the API description are public.
  EXPECT_EQ(as("").get("/health").status, 200);
  EXPECT_EQ(as("").get("/version").status, 200);
  EXPECT_EQ(as("").get("/openapi.json").status, 200);
}

TEST_F(Access, ViewerReadsAndComputes) {
  Client v = as(kViewer);
  EXPECT_EQ(v.get("/vehicles").status, 200);
  EXPECT_EQ(v.get("/setups/1/history").status, 200);
  EXPECT_EQ(v.get("/export").status, 200);
  EXPECT_EQ(v.post("/trim", kTrim).status, 200);
  EXPECT_EQ(v.post("/sweep", {{"vehicle_id", 1}, {"speed", 30}, {"ax", 0}, {"ay", 0}}).status, 200);
  auto write = v.post("/vehicles/1/setups", {{"name", "x"}, {"values", api::json::object()}});
  EXPECT_EQ(write.status, 403) << write;
  EXPECT_EQ(write.code(), "forbidden");
  EXPECT_NE(write.doc["detail"].get<std::string>().find("engineer"), std::string::npos);
  EXPECT_EQ(v.put("/setups/1", {{"name", "x"}, {"values", api::json::object()}, {"version", 1}}).status, 403);
  EXPECT_EQ(v.del("/setups/1").status, 403);
  EXPECT_EQ(v.post("/import", api::json::object()).status, 403);
}

TEST_F(Access, EngineerWritesButDoesNotDeleteOrImport) {
  Client e = as(kEngineer);
  auto created = e.post("/vehicles/1/setups", {{"name", "engineer's"}, {"parent_id", 1}, {"values", {{"rider.mass", 75}}}});
  ASSERT_EQ(created.status, 201) << created;
  EXPECT_EQ(created.doc["author"], "eng");  // the token's name is the default author
  EXPECT_EQ(e.post("/tracks", {{"name", "t"}, {"conditions", api::json::array()}}).status, 201);
  const std::string at = "/setups/" + std::to_string(created.doc["id"].get<int>());
  EXPECT_EQ(e.del(at).status, 403);
  EXPECT_EQ(e.post("/import", e.get("/export").doc).status, 403);
  EXPECT_NE(server_.log().find("user=eng"), std::string::npos);
}

// Optimising is computing (a viewer may); saving the result as a setup is writing (engineer).
TEST_F(Access, OptimizeComputesForViewersAndSavesForEngineers) {
  const api::json req = {{"setup_id", 1},
                         {"conditions", {{{"name", "static"}, {"speed", 0}}}},
                         {"targets", {{{"condition", "static"}, {"quantity", "caster"}, {"value", 0.43}}}},
                         {"independents", {{{"path", "fork.offset_z"}, {"min", 0.44}, {"max", 0.56}}}}};
  EXPECT_EQ(as(kViewer).post("/optimize", req).status, 200);
  api::json save = req;
  save["save_as"] = {{"name", "lower caster"}};
  auto refused = as(kViewer).post("/optimize", save);
  EXPECT_EQ(refused.status, 403) << refused;
  EXPECT_EQ(refused.code(), "forbidden");
  auto saved = as(kEngineer).post("/optimize", save);
  ASSERT_EQ(saved.status, 200) << saved;
  auto setup = as(kEngineer).get("/setups/" + std::to_string(saved.doc["saved_setup_id"].get<int>()));
  EXPECT_EQ(setup.doc["author"], "eng");
  EXPECT_EQ(setup.doc["parent_id"], 1);
}

TEST_F(Access, AdminDeletesAndImports) {
  Client a = as(kAdmin);
  auto created = a.post("/vehicles/1/setups", {{"name", "tmp"}, {"values", api::json::object()}});
  ASSERT_EQ(created.status, 201);
  EXPECT_EQ(a.del("/setups/" + std::to_string(created.doc["id"].get<int>())).status, 200);
  auto exported = a.get("/export");
  EXPECT_EQ(a.post("/import", exported.doc).status, 200);
}

TEST(TokensFile, KeepsOnlyHashesAndRefusesBadLines) {
  const std::string line = server::token_line("alice", server::Role::engineer, "s3cret-token-value");
  EXPECT_EQ(line.find("s3cret"), std::string::npos);
  EXPECT_EQ(line, "alice engineer sha256:" + server::sha256_hex("s3cret-token-value"));
  // SHA-256 itself, against the FIPS 180-2 example.
  EXPECT_EQ(server::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  auto table = server::TokenTable::parse(line + "\n");
  ASSERT_TRUE(table.has_value());
  ASSERT_NE(table->find("s3cret-token-value"), nullptr);
  EXPECT_EQ(table->find("s3cret-token-value")->name, "alice");
  EXPECT_EQ(table->find("s3cret-token-valuE"), nullptr);
  EXPECT_EQ(table->find(""), nullptr);
  auto bad = server::TokenTable::parse("alice root sha256:abc\nbob viewer plaintext\n");
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().issues.size(), 2u);
  EXPECT_FALSE(server::TokenTable::parse("# nothing\n").has_value());
  auto t1 = server::random_token(), t2 = server::random_token();
  ASSERT_TRUE(t1 && t2);
  EXPECT_EQ(t1->size(), 64u);
  EXPECT_NE(*t1, *t2);
}

TEST(Loopback, OnlyLoopbackAddressesCount) {
  for (const char* a : {"127.0.0.1", "127.1.2.3", "::1", "localhost"}) EXPECT_TRUE(server::is_loopback(a)) << a;
  for (const char* a : {"0.0.0.0", "192.168.1.10", "::", "10.0.0.1", "example.com", ""}) EXPECT_FALSE(server::is_loopback(a)) << a;
}

}  // namespace
}  // namespace pitlane::test
