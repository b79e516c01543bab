// The dashboard's HTTP side without a server or a browser: GET / and the static files (types,
// caching headers, 304, traversal refused, 404), the text page for Accept: text/plain or missing
// files, the run downloads (/runs/ID.h5 and .csv) behind run.get's own role check, and the
// WebSocket subprotocol that carries a browser's token.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "http_routes.hpp"
#include "static_files.hpp"

namespace rheovane::daemon {
namespace {

namespace fs = std::filesystem;
using jsonrpc::json;
using ::testing::HasSubstr;
using ::testing::Not;

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
}

std::string header(const http_routes::Reply& reply, const std::string& name) {
  for (const auto& [key, value] : reply.headers) {
    if (key == name) return value;
  }
  return "";
}

class StaticRoutes : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("rheovane-static-" + std::to_string(::getpid()));
    fs::remove_all(root_);
    write(root_ / "web" / "index.html", "<!doctype html><title>rheovane</title>");
    write(root_ / "web" / "app.css", "body{}");
    write(root_ / "web" / "js" / "main.js", "import x from '../lib/uPlot.esm.js';");
    write(root_ / "web" / "lib" / "uPlot.esm.js", "export default 1;");
    write(root_ / "web" / ".hidden", "secret");
    write(root_ / "secret.txt", "outside the web root");
    write(root_ / "runs" / "run-1.h5", std::string("\x89HDF\r\n\x1a\n", 8) + "rest");
    files_ = StaticFiles({root_ / "missing", root_ / "web"});
    dispatcher_.set_authorizer([](const std::string&, const jsonrpc::CallContext& ctx) {
      if (ctx.role.empty()) throw jsonrpc::RpcError(jsonrpc::code::forbidden, "run.get needs the observer role");
    });
    dispatcher_.add("run.get", [this](const json& params, const jsonrpc::CallContext&) {
      const auto id = params.at("id").get<std::string>();
      if (id == "run-live") return json{{"id", id}, {"state", "running"}};
      if (id != "run-1") throw jsonrpc::RpcError(jsonrpc::code::not_found, "no run with id '" + id + "'");
      return json{{"id", id}, {"state", "complete"}, {"file", (root_ / "runs" / "run-1.h5").string()},
                  {"points", json::array({{{"index", 0}, {"frequency_hz", 60.0}, {"omega_rad_s", 0.0}, {"omega_err_rad_s", 0.0},
                                           {"repeat", 0}, {"regime", "frictional"}, {"status", "ok"}, {"message", ""}},
                                          {{"index", 1}, {"frequency_hz", 120.0}, {"omega_rad_s", nullptr},
                                           {"omega_err_rad_s", nullptr}, {"repeat", 0}, {"regime", "fluidized"},
                                           {"status", "failed"}, {"message", "a, \"quoted\" note"}}})}};
    }, {"one run", json::array({{{"name", "id"}, {"schema", {{"type", "string"}}}}})});
  }
  void TearDown() override { fs::remove_all(root_); }

  http_routes::Reply get(const std::string& target, const std::string& accept = "", const std::string& etag = "",
                         const std::string& role = "observer") {
    http_routes::Request request{"GET", target, "", "", accept, etag};
    return http_routes::route(request, dispatcher_, {"http", "127.0.0.1:1", role.empty() ? "" : "someone", role}, files_);
  }

  fs::path root_;
  StaticFiles files_;
  jsonrpc::Dispatcher dispatcher_{"rheovaned", "test"};
};

TEST_F(StaticRoutes, RootIsTheDashboardWithContentTypeAndRevalidation) {
  ASSERT_TRUE(files_.available());
  EXPECT_EQ(*files_.root(), root_ / "web");  // the first candidate holding index.html
  const auto page = get("/");
  EXPECT_EQ(page.status, 200U);
  EXPECT_EQ(page.content_type, "text/html; charset=utf-8");
  EXPECT_THAT(page.body, HasSubstr("<title>rheovane</title>"));
  EXPECT_EQ(header(page, "Cache-Control"), "no-cache");
  EXPECT_EQ(header(page, "X-Content-Type-Options"), "nosniff");
  const auto etag = header(page, "ETag");
  ASSERT_FALSE(etag.empty());
  EXPECT_EQ(etag.front(), '"');
  const auto again = get("/", "", etag);
  EXPECT_EQ(again.status, 304U);
  EXPECT_TRUE(again.body.empty());
  EXPECT_EQ(get("/?token=abc").status, 200U);  // the query is not part of the path
}

TEST_F(StaticRoutes, EachFileGetsItsTypeAndTheLibraryItsETag) {
  EXPECT_EQ(get("/app.css").content_type, "text/css; charset=utf-8");
  // Module scripts must be JavaScript, or the browser refuses them.
  EXPECT_EQ(get("/js/main.js").content_type, "text/javascript; charset=utf-8");
  const auto lib = get("/lib/uPlot.esm.js");
  EXPECT_EQ(lib.status, 200U);
  EXPECT_EQ(lib.body, "export default 1;");
  EXPECT_FALSE(header(lib, "ETag").empty());
  EXPECT_EQ(StaticFiles::content_type_of("a.svg"), "image/svg+xml");
  EXPECT_EQ(StaticFiles::content_type_of("a.weird"), "application/octet-stream");
}

TEST_F(StaticRoutes, TraversalAndHiddenFilesAreRefused) {
  for (const char* target : {"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E%2Fsecret.txt",
                             "/js/%2e%2e/%2e%2e/secret.txt", "//etc/passwd", "/.hidden", "/js/./main.js",
                             "/..%5csecret.txt", "/%00index.html", "/%zz", "/%2"}) {
    const auto reply = get(target);
    EXPECT_EQ(reply.status, 400U) << target;
    EXPECT_THAT(reply.body, Not(HasSubstr("outside the web root"))) << target;
    EXPECT_THAT(reply.body, Not(HasSubstr("secret\n"))) << target;
  }
  // An absolute-form target (a proxy request) does not start with '/': refused too.
  EXPECT_EQ(get("http://127.0.0.1:1/index.html").status, 400U);
}

TEST_F(StaticRoutes, UnknownFilesAre404AndOtherMethods405) {
  const auto missing = get("/nope.js");
  EXPECT_EQ(missing.status, 404U);
  EXPECT_THAT(missing.body, HasSubstr("the dashboard is at /"));
  EXPECT_EQ(get("/js").status, 404U);  // a directory is not a file
  http_routes::Request post{"POST", "/app.css", "text/css", "x", "", ""};
  const auto refused = http_routes::route(post, dispatcher_, {}, files_);
  EXPECT_EQ(refused.status, 405U);
  EXPECT_EQ(refused.allow, "GET");
  http_routes::Request post_unknown{"POST", "/not-rpc", "application/json", "{}", "", ""};
  EXPECT_EQ(http_routes::route(post_unknown, dispatcher_, {}, files_).status, 404U);  // a mistyped API URL
}

TEST_F(StaticRoutes, TextPageForTextClientsAndWhenTheFilesAreMissing) {
  const auto text = get("/", "text/plain");
  EXPECT_EQ(text.status, 200U);
  EXPECT_EQ(text.content_type, "text/plain; charset=utf-8");
  EXPECT_THAT(text.body, HasSubstr("POST /rpc"));
  EXPECT_THAT(text.body, HasSubstr((root_ / "web").string()));
  EXPECT_THAT(get("/", "text/html,text/plain;q=0.8").content_type, HasSubstr("text/html"));  // a browser

  files_ = StaticFiles({root_ / "missing", root_ / "also-missing"});
  const auto fallback = get("/");
  EXPECT_EQ(fallback.status, 200U);
  EXPECT_THAT(fallback.body, HasSubstr("not found; looked in:"));
  EXPECT_THAT(fallback.body, HasSubstr((root_ / "also-missing").string()));
  EXPECT_EQ(get("/app.css").status, 404U);
}

TEST_F(StaticRoutes, RunDownloadsGoThroughRunGet) {
  const auto h5 = get("/runs/run-1.h5");
  ASSERT_EQ(h5.status, 200U) << h5.body;
  EXPECT_EQ(h5.content_type, "application/x-hdf5");
  EXPECT_EQ(h5.body.substr(0, 8), std::string("\x89HDF\r\n\x1a\n", 8));
  EXPECT_EQ(header(h5, "Content-Disposition"), "attachment; filename=\"run-1.h5\"");

  const auto csv = get("/runs/run-1.csv");
  ASSERT_EQ(csv.status, 200U);
  EXPECT_EQ(csv.content_type, "text/csv; charset=utf-8");
  EXPECT_EQ(csv.body,
            "index,frequency_hz,omega_rad_s,omega_err_rad_s,repeat,regime,status,message\n"
            "0,60,0,0,0,frictional,ok,\n"
            "1,120,,,0,fluidized,failed,\"a, \"\"quoted\"\" note\"\n");

  EXPECT_EQ(get("/runs/run-1.h5", "", "", "").status, 403U);  // run.get's authorizer refused it
  const auto unknown = get("/runs/run-9.h5");
  EXPECT_EQ(unknown.status, 404U);
  EXPECT_THAT(unknown.body, HasSubstr("no run with id 'run-9'"));
  EXPECT_EQ(get("/runs/run-live.h5").status, 409U);
  for (const char* bad : {"/runs/run-1.txt", "/runs/..%2fsecret.h5", "/runs/.run-1.h5", "/runs/a/b.h5", "/runs/"}) {
    EXPECT_EQ(get(bad).status, 404U) << bad;
  }
  EXPECT_TRUE(http_routes::is_api_target("/runs/run-1.h5?x=1"));  // the transport asks for a token
  EXPECT_FALSE(http_routes::is_api_target("/js/main.js"));
}

TEST(WebSocketToken, TheSubprotocolCarriesTheToken) {
  EXPECT_EQ(http_routes::websocket_protocol_token("rheovane.v1, bearer.rv1_abc"), "rv1_abc");
  EXPECT_EQ(http_routes::websocket_protocol_token("bearer.rv1_abc,rheovane.v1"), "rv1_abc");
  EXPECT_EQ(http_routes::websocket_protocol_token("rheovane.v1"), "");
  EXPECT_EQ(http_routes::websocket_protocol_token("bearer."), "");
  EXPECT_TRUE(http_routes::offers_websocket_protocol("rheovane.v1, bearer.x"));
  EXPECT_FALSE(http_routes::offers_websocket_protocol("rheovane.v2, bearer.x"));
}

}  // namespace
}  // namespace rheovane::daemon
