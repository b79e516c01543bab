// Tokens, the role table and the authorizer, Origins and the safety lane test, the audit journal:
// the pure parts of access control, without a server.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

#include "http_routes.hpp"
#include "rpc_workers.hpp"
#include "rheovane/daemon/audit.hpp"
#include "rheovane/daemon/auth.hpp"

namespace rheovane::daemon {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

fs::path temp_dir() {
  auto dir = fs::temp_directory_path() / ("rheovane-auth-" + std::to_string(::getpid()) + "-" +
                                          ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(Tokens, AddedTokenAuthenticatesWithItsNameAndRoleAndOnlyItsHashIsStored) {
  const auto file = temp_dir() / "tokens";
  TokenStore store(file);
  const std::string token = store.add("alice", Role::operator_);
  EXPECT_THAT(token, ::testing::MatchesRegex("rv1_[0-9a-f]{64}"));
  const auto who = store.authenticate(token);
  ASSERT_TRUE(who);
  EXPECT_EQ(who->name, "alice");
  EXPECT_EQ(who->role, Role::operator_);
  std::ifstream in(file);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_THAT(text, ::testing::Not(HasSubstr(token)));
  EXPECT_THAT(text, HasSubstr(sha256_hex(token)));
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600U);
}

TEST(Tokens, WrongAndRevokedTokensAreRefusedAlsoByAStoreThatLoadedThemEarlier) {
  const auto file = temp_dir() / "tokens";
  TokenStore daemon_view(file);
  TokenStore command_view(file);
  const std::string token = command_view.add("bob", Role::admin);
  EXPECT_TRUE(daemon_view.authenticate(token));  // rereads the file it did not write
  EXPECT_FALSE(daemon_view.authenticate(token + "0"));
  EXPECT_FALSE(daemon_view.authenticate(""));
  EXPECT_TRUE(command_view.revoke("bob"));
  EXPECT_FALSE(daemon_view.authenticate(token));
  EXPECT_FALSE(command_view.revoke("bob"));
}

TEST(Tokens, NamesAreUniqueAndValidated) {
  TokenStore store(temp_dir() / "tokens");
  store.add("carol", Role::observer);
  EXPECT_THROW(store.add("carol", Role::admin), AuthError);
  EXPECT_THROW(store.add("bad name", Role::admin), AuthError);
  EXPECT_THROW(store.add("", Role::admin), AuthError);
}

TEST(Tokens, AFileOthersCanReadIsRefusedNamingTheFix) {
  const auto file = temp_dir() / "tokens";
  TokenStore(file).add("dave", Role::admin);
  fs::permissions(file, fs::perms::group_read | fs::perms::others_read, fs::perm_options::add);
  try {
    TokenStore again(file);
    FAIL() << "a group/world-readable tokens file was accepted";
  } catch (const AuthError& e) {
    EXPECT_THAT(e.what(), HasSubstr("chmod 600"));
  }
}

TEST(Tokens, AMalformedLineIsRefusedNamingFileAndLine) {
  const auto file = temp_dir() / "tokens";
  {
    std::ofstream out(file);
    out << "# comment\nalice operator " << std::string(64, 'a') << "\nbob superuser " << std::string(64, 'b') << "\n";
  }
  fs::permissions(file, fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace);
  try {
    read_tokens_file(file);
    FAIL();
  } catch (const AuthError& e) {
    EXPECT_THAT(e.what(), HasSubstr(file.string() + ":3"));
  }
}

TEST(Roles, TableFollowsTheContractAndUnknownMethodsNeedAdmin) {
  EXPECT_EQ(required_role("rig.status"), Role::observer);
  EXPECT_EQ(required_role("rpc.discover"), Role::observer);
  EXPECT_EQ(required_role("live.subscribe"), Role::observer);
  EXPECT_EQ(required_role("sweep.start"), Role::operator_);
  EXPECT_EQ(required_role("sweep.abort"), Role::operator_);
  EXPECT_EQ(required_role("rig.reset"), Role::operator_);
  EXPECT_EQ(required_role("audit.list"), Role::operator_);
  EXPECT_EQ(required_role("token.add"), Role::admin);
  EXPECT_EQ(required_role("config.reload"), Role::admin);
  EXPECT_TRUE(is_journaled("sweep.start"));
  EXPECT_FALSE(is_journaled("run.list"));
}

jsonrpc::json call(const jsonrpc::Dispatcher& d, const std::string& method, const std::string& role) {
  const auto text = d.handle(R"({"jsonrpc":"2.0","id":1,"method":")" + method + R"("})",
                             jsonrpc::CallContext{"http", "127.0.0.1:1", role.empty() ? "" : "someone", role});
  return jsonrpc::json::parse(*text);
}

TEST(Roles, AuthorizerRefusesBeforeTheHandlerRunsWithCodesThatNameTheNeededRole) {
  jsonrpc::Dispatcher d("t", "1");
  int started = 0;
  d.add("sweep.start", [&](const jsonrpc::json&, const jsonrpc::CallContext&) { return ++started; });
  install_authorizer(d);
  const auto none = call(d, "sweep.start", "");
  EXPECT_EQ(none["error"]["code"], jsonrpc::code::unauthenticated);
  EXPECT_THAT(none["error"]["message"].get<std::string>(), HasSubstr("operator"));
  const auto observer = call(d, "sweep.start", "observer");
  EXPECT_EQ(observer["error"]["code"], jsonrpc::code::forbidden);
  EXPECT_THAT(observer["error"]["message"].get<std::string>(), HasSubstr("needs role operator"));
  EXPECT_EQ(started, 0);
  EXPECT_EQ(call(d, "sweep.start", "operator")["result"], 1);
  EXPECT_EQ(call(d, "sweep.start", "admin")["result"], 2);
  EXPECT_EQ(call(d, "rpc.discover", "")["error"]["code"], jsonrpc::code::unauthenticated);
  EXPECT_TRUE(call(d, "rpc.discover", "observer").contains("result"));
}

TEST(Origins, OwnOriginsAndListedOnesPassOthersDoNot) {
  using http_routes::origin_allowed;
  EXPECT_TRUE(origin_allowed("", 7410, {}));
  EXPECT_TRUE(origin_allowed("http://127.0.0.1:7410", 7410, {}));
  EXPECT_TRUE(origin_allowed("http://LOCALHOST:7410/", 7410, {}));
  EXPECT_FALSE(origin_allowed("http://127.0.0.1:7411", 7410, {}));
  EXPECT_FALSE(origin_allowed("http://evil.example", 7410, {}));
  EXPECT_FALSE(origin_allowed("null", 7410, {}));
  EXPECT_FALSE(origin_allowed("http://127.0.0.1:7410.evil.example", 7410, {}));
  EXPECT_TRUE(origin_allowed("https://lab-pc:8443", 7410, {"https://lab-pc:8443"}));
}

TEST(Transport, BearerTokensAndTheSafetyLane) {
  EXPECT_EQ(http_routes::bearer_token("Bearer abc"), "abc");
  EXPECT_EQ(http_routes::bearer_token("bearer  abc "), "abc");
  EXPECT_EQ(http_routes::bearer_token("Basic abc"), "");
  EXPECT_TRUE(http_routes::is_safety_request(R"({"jsonrpc":"2.0","id":1,"method":"sweep.abort"})"));
  EXPECT_TRUE(http_routes::is_safety_request(R"({"method": "rig.reset"})"));
  EXPECT_FALSE(http_routes::is_safety_request(R"({"method":"run.list"})"));
  EXPECT_FALSE(http_routes::is_safety_request(std::string(5000, ' ') + R"("sweep.abort")"));
}

TEST(Transport, TheQuickLaneTakesSmallSingleReadsFromMemoryOnly) {
  EXPECT_EQ(http_routes::peek_method(R"({"jsonrpc":"2.0","id":1,"method" : "rig.status"})"), "rig.status");
  EXPECT_EQ(http_routes::peek_method(R"({"id":1,"params":{"x":"method"}})"), "");
  EXPECT_EQ(http_routes::peek_method(R"({"method":"rig\u002estatus"})"), "");  // an escape: not guessed
  EXPECT_TRUE(http_routes::is_quick_read(R"({"jsonrpc":"2.0","id":1,"method":"rig.status"})"));
  EXPECT_TRUE(http_routes::is_quick_read(R"( {"method":"sweep.status","id":2})"));
  EXPECT_FALSE(http_routes::is_quick_read(R"([{"method":"rig.status","id":1}])"));  // a batch
  EXPECT_FALSE(http_routes::is_quick_read(R"({"method":"run.list","id":1})"));     // reads the disk
  EXPECT_FALSE(http_routes::is_quick_read(R"({"method":"sweep.start","id":1})"));
  EXPECT_FALSE(http_routes::is_quick_read(R"({"method":"rig.status","pad":")" + std::string(5000, 'x') + "\"}"));
}

// Answered on the I/O thread itself: only a read that copies a few fields, and only when no
// crafted body can make the dispatcher see another method than the text test saw (a second
// "method" key, spelled plainly or with an escape, would win the real parse).
TEST(Transport, OnlyBoundedMemoryReadsAreAnsweredOnTheIoThread) {
  EXPECT_TRUE(http_routes::is_memory_read(R"({"jsonrpc":"2.0","id":1,"method":"rig.status"})"));
  EXPECT_TRUE(http_routes::is_memory_read(R"( {"method":"live.status","id":2})"));
  EXPECT_FALSE(http_routes::is_memory_read(R"({"method":"sweep.status","id":1})"));  // the run's points: unbounded
  EXPECT_FALSE(http_routes::is_memory_read(R"([{"method":"rig.status","id":1}])"));
  EXPECT_FALSE(http_routes::is_memory_read(R"({"method":"rig.status","method":"sweep.start","id":1})"));
  EXPECT_FALSE(http_routes::is_memory_read(R"({"method":"rig.status","\u006dethod":"sweep.start","id":1})"));
  EXPECT_FALSE(http_routes::is_memory_read(R"({"method":"rig.status","id":")" + std::string(600, '7') + "\"}"));
  EXPECT_FALSE(http_routes::is_memory_read(R"({"method":"sweep.start","id":1})"));
}

TEST(Transport, AnIoThreadJobRunsAtOnceOnTheCallersThreadAndNotOnceThePoolHasStopped) {
  WorkerPool pool(1, 4);
  std::thread::id ran_on;
  ASSERT_TRUE(pool.submit(Lane::io_thread, [&] { ran_on = std::this_thread::get_id(); }));
  EXPECT_EQ(ran_on, std::this_thread::get_id());
  EXPECT_TRUE(pool.submit(Lane::io_thread, [] { throw std::runtime_error("a handler bug"); }));  // contained
  pool.stop();
  bool ran = false;
  EXPECT_FALSE(pool.submit(Lane::io_thread, [&] { ran = true; }));
  EXPECT_FALSE(ran);
}

TEST(AuditJournal, EntriesAreAppendedNumberedAcrossReopensAndFiltered) {
  const auto file = temp_dir() / "audit.jsonl";
  {
    AuditJournal j(file);
    j.record({"sweep.start", "alice", "operator", "127.0.0.1:5", "sweep.start", {{"amplitude_mm", 0.02}}, "ok", ""});
    j.record({"auth.refused", "", "", "127.0.0.1:6", "sweep.abort", nullptr, "refused", "no token"});
  }
  AuditJournal j(file);
  j.record({"daemon.stop", "", "", "", "", nullptr, "ok", ""});
  const auto all = j.list("", 100);
  ASSERT_EQ(all.size(), 3U);
  EXPECT_EQ(all[0]["seq"], 1);
  EXPECT_EQ(all[2]["seq"], 3);
  EXPECT_EQ(all[0]["principal"], "alice");
  EXPECT_EQ(all[1]["outcome"], "refused");
  EXPECT_EQ(j.list("", 1).at(0)["action"], "daemon.stop");
  EXPECT_TRUE(j.list("9999", 10).empty());
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600U);
}

}  // namespace
}  // namespace rheovane::daemon

namespace rheovane::daemon {
namespace {

// The lanes do not share threads: with every normal worker held by a long job (a 10 000-call
// batch), a quick read and a safety request still run at once.
TEST(Transport, QuickAndPriorityJobsRunWhileEveryNormalWorkerIsBusy) {
  WorkerPool pool(1, 4);
  std::promise<void> release;
  auto released = release.get_future().share();
  std::promise<void> normal_started;
  ASSERT_TRUE(pool.submit(Lane::normal, [&] {
    normal_started.set_value();
    released.wait();
  }));
  normal_started.get_future().wait();
  for (const Lane lane : {Lane::quick, Lane::priority}) {
    std::promise<void> ran;
    auto done = ran.get_future();
    ASSERT_TRUE(pool.submit(lane, [&] { ran.set_value(); }));
    EXPECT_EQ(done.wait_for(std::chrono::seconds(5)), std::future_status::ready);
  }
  release.set_value();
  pool.stop();
}

}  // namespace
}  // namespace rheovane::daemon
