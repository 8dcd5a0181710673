// pitlane-server as a user runs it: a real process on an ephemeral loopback port; seeding, clean
// shutdown on SIGTERM with a request in flight, the loopback rule, the token commands.
#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <regex>

#include "process_support.hpp"
#include "server_support.hpp"

namespace pitlane::test {
namespace {

const std::string kServer = PITLANE_SERVER;

TEST(ServerProcess, SeedsServesAndStopsCleanlyOnSigtermFinishingARequestInFlight) {
  TempDir dir;
  const std::string db = dir.file("pit.db");
  Process p({kServer, "--db", db, "--port", "0", "--threads", "4"});
  const int port = std::stoi(p.wait_for(kListening));
  EXPECT_NE(p.err().find("seeded"), std::string::npos) << p.err();
  Client c(port);
  ASSERT_EQ(c.get("/health").status, 200);
  c.close();  // an idle kept-alive connection would hold the shutdown up to its timeout
  // A sweep of ~10^4 trims takes a few tenths of a second: SIGTERM arrives while it runs.
  Response sweep;
  std::thread t([&] {
    Client slow(port);
    sweep = slow.post("/sweep", {{"vehicle_id", 1}, {"speed", 40}, {"ax", {{"from", -8}, {"to", 5}, {"step", 0.13}}},
                                 {"ay", {{"from", 0}, {"to", 6}, {"step", 0.06}}}},
                      {{"Accept", "text/csv"}});
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  p.signal(SIGTERM);
  t.join();
  EXPECT_EQ(sweep.status, 200);
  EXPECT_EQ(std::count(sweep.body.begin(), sweep.body.end(), '\n'), 1 + 101 * 101);  // header and rows
  EXPECT_EQ(p.wait_exit(), 0) << p.err();
  EXPECT_NE(p.err().find("SIGTERM: stopping"), std::string::npos);
  EXPECT_NE(p.err().find("database closed"), std::string::npos);
  EXPECT_NE(p.err().find("POST /api/v1/sweep 200"), std::string::npos) << p.err();

  // Started again on the same file: not seeded again, and the sweep's run was kept.
  Process again({kServer, "--db", db, "--port", "0"});
  const int port2 = std::stoi(again.wait_for(kListening));
  EXPECT_EQ(again.err().find("seeded"), std::string::npos);
  Client c2(port2);
  auto runs = c2.get("/runs");
  c2.close();
  ASSERT_EQ(runs.doc["runs"].size(), 1u);
  EXPECT_EQ(runs.doc["runs"][0]["kind"], "sweep");
  again.signal(SIGINT);
  EXPECT_EQ(again.wait_exit(), 0);
}

TEST(ServerProcess, TheServersTrimIsTheClisTrim) {
  TempDir dir;
  Process cli({PITLANE_CLI, "trim", "--speed", "60", "--ax", "-8", "--ay", "0", "--front-brake-share", "1", "--json"});
  EXPECT_EQ(cli.wait_exit(), 0) << cli.err();
  const api::json expected = api::json::parse(cli.out());
  Process p({kServer, "--db", dir.file("pit.db"), "--port", "0"});
  const int port = std::stoi(p.wait_for(kListening));
  auto r = Client(port).post("/trim", {{"vehicle_id", 1}, {"conditions", {{{"speed", 60}, {"ax", -8}, {"ay", 0}, {"front_brake_share", 1}}}}});
  ASSERT_EQ(r.status, 200) << r;
  EXPECT_EQ(r.doc["trims"][0], expected);
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait_exit(), 0);
}

TEST(ServerProcess, RefusesANonLoopbackAddressWithoutTokens) {
  TempDir dir;
  Process p({kServer, "--db", dir.file("x.db"), "--bind", "0.0.0.0", "--port", "0"});
  EXPECT_EQ(p.wait_exit(), 1);
  EXPECT_NE(p.err().find("without --tokens"), std::string::npos) << p.err();
  EXPECT_FALSE(fs::exists(dir.file("x.db")));  // refused before touching anything
}

TEST(ServerProcess, NewTokenAndHashTokenWriteATokensFileTheServerReads) {
  TempDir dir;
  Process make({kServer, "--new-token", "alice", "--role", "engineer"});
  EXPECT_EQ(make.wait_exit(), 0);
  std::smatch m;
  const std::string err = make.err();
  ASSERT_TRUE(std::regex_search(err, m, std::regex("token for alice \\(engineer\\): ([0-9a-f]{64})"))) << err;
  const std::string token = m[1];
  EXPECT_EQ(make.out().find(token), std::string::npos);  // only the hash goes to the file
  Process hash({kServer, "--hash-token", "--new-token", "bob", "--role", "viewer"}, "bobs-own-long-token\n");
  EXPECT_EQ(hash.wait_exit(), 0);
  EXPECT_EQ(hash.out(), server::token_line("bob", server::Role::viewer, "bobs-own-long-token") + "\n");

  const std::string file = dir.file("tokens.txt");
  std::ofstream(file) << make.out() << hash.out();
  // With tokens, a non-loopback bind is allowed; the test still listens on loopback only.
  Process p({kServer, "--db", dir.file("t.db"), "--port", "0", "--tokens", file});
  const int port = std::stoi(p.wait_for(kListening));
  EXPECT_NE(p.err().find("2 token(s)"), std::string::npos);
  EXPECT_EQ(Client(port).get("/vehicles").status, 401);
  EXPECT_EQ(Client(port, token).get("/vehicles").status, 200);
  EXPECT_EQ(Client(port, "bobs-own-long-token").post("/vehicles", api::json::object()).status, 403);
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait_exit(), 0);

  std::ofstream(dir.file("bad.txt")) << "alice engineer plaintext-token\n";
  Process bad({kServer, "--db", dir.file("t.db"), "--port", "0", "--tokens", dir.file("bad.txt")});
  EXPECT_EQ(bad.wait_exit(), 2);
  EXPECT_NE(bad.err().find("bad.txt:1"), std::string::npos) << bad.err();
}

}  // namespace
}  // namespace pitlane::test
