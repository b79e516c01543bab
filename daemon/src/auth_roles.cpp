// The role table (contract C6), the authorizer that enforces it, and the token methods. One
// table, next to method registration: a method missing from it needs admin.
#include <algorithm>
#include <array>

#include <fmt/format.h>

#include "rheovane/daemon/auth.hpp"

namespace rheovane::daemon {
namespace {

using jsonrpc::json;
using jsonrpc::RpcError;

struct MethodAccess {
  std::string_view method;
  Role role;
  bool journaled;  // changes the rig or the daemon: goes to the audit trail
};

constexpr std::array method_access{
    // observer: reads
    MethodAccess{"rig.status", Role::observer, false},
    MethodAccess{"sweep.status", Role::observer, false},
    MethodAccess{"run.list", Role::observer, false},
    MethodAccess{"run.get", Role::observer, false},
    MethodAccess{"rpc.discover", Role::observer, false},
    MethodAccess{"live.subscribe", Role::observer, false},
    MethodAccess{"live.unsubscribe", Role::observer, false},
    MethodAccess{"live.status", Role::observer, false},
    MethodAccess{"queue.list", Role::observer, false},
    MethodAccess{"queue.get", Role::observer, false},
    MethodAccess{"calibration.status", Role::observer, false},
    // operator: drives the rig
    MethodAccess{"sweep.start", Role::operator_, true},
    MethodAccess{"sweep.abort", Role::operator_, true},
    MethodAccess{"sweep.pause", Role::operator_, true},
    MethodAccess{"sweep.resume", Role::operator_, true},
    MethodAccess{"rig.reset", Role::operator_, true},
    MethodAccess{"queue.add", Role::operator_, true},
    MethodAccess{"queue.move", Role::operator_, true},
    MethodAccess{"queue.remove", Role::operator_, true},
    MethodAccess{"queue.clear", Role::operator_, true},
    MethodAccess{"queue.start", Role::operator_, true},
    MethodAccess{"queue.stop", Role::operator_, true},
    MethodAccess{"queue.continue", Role::operator_, true},
    MethodAccess{"calibration.start", Role::operator_, true},
    MethodAccess{"audit.list", Role::operator_, false},
    // admin: the daemon itself
    MethodAccess{"token.list", Role::admin, false},
    MethodAccess{"token.add", Role::admin, true},
    MethodAccess{"token.revoke", Role::admin, true},
};

const MethodAccess* find_access(std::string_view method) {
  const auto it = std::find_if(method_access.begin(), method_access.end(),
                               [&](const MethodAccess& a) { return a.method == method; });
  return it == method_access.end() ? nullptr : &*it;
}

json token_json(const TokenRecord& t) { return json{{"name", t.name}, {"role", std::string(role_name(t.role))}}; }

json name_param(const char* description) {
  return json{{"name", "name"}, {"required", true}, {"description", description}, {"schema", {{"type", "string"}}}};
}

}  // namespace

Role required_role(std::string_view method) {
  const auto* access = find_access(method);
  return access ? access->role : Role::admin;
}

bool is_journaled(std::string_view method) {
  const auto* access = find_access(method);
  return access ? access->journaled : true;
}

void install_authorizer(jsonrpc::Dispatcher& dispatcher) {
  dispatcher.set_authorizer([](const std::string& method, const jsonrpc::CallContext& ctx) {
    const Role needed = required_role(method);
    const auto held = parse_role(ctx.role);
    if (!held) {
      throw RpcError(jsonrpc::code::unauthenticated,
                     fmt::format("unauthenticated: '{}' needs a token with role {} or higher; send it as "
                                 "'Authorization: Bearer TOKEN' (the rheovane CLI reads the local token by itself; "
                                 "elsewhere use --token or RHEOVANE_TOKEN)",
                                 method, role_name(needed)),
                     json{{"needed_role", std::string(role_name(needed))}});
    }
    if (*held < needed) {
      throw RpcError(jsonrpc::code::forbidden,
                     fmt::format("forbidden: '{}' needs role {}; token '{}' has role {} (ask an admin for a token "
                                 "with 'rheovaned token add NAME --role {}')",
                                 method, role_name(needed), ctx.principal, ctx.role, role_name(needed)),
                     json{{"needed_role", std::string(role_name(needed))}, {"role", ctx.role}});
    }
  });
}

void register_token_api(jsonrpc::Dispatcher& dispatcher, TokenStore& tokens) {
  const json role_param{{"name", "role"}, {"required", true}, {"description", "observer | operator | admin"},
                        {"schema", {{"type", "string"}}}};
  dispatcher.add(
      "token.list",
      [&tokens](const json&, const jsonrpc::CallContext&) {
        json list = json::array();
        for (const auto& t : tokens.list()) list.push_back(token_json(t));
        return json{{"tokens", list}, {"file", tokens.file().string()}};
      },
      {"The tokens the daemon accepts: names and roles (never the tokens)", json::array(),
       {{"name", "tokens"}, {"schema", {{"type", "object"}}}}});
  dispatcher.add(
      "token.add",
      [&tokens](const json& params, const jsonrpc::CallContext&) {
        const std::string name = jsonrpc::require_string(params, "name");
        const std::string role_text = jsonrpc::require_string(params, "role");
        const auto role = parse_role(role_text);
        if (!role) {
          throw RpcError(jsonrpc::code::invalid_params,
                         fmt::format("invalid parameter 'role': '{}' is not one of observer, operator, admin", role_text));
        }
        try {
          return json{{"name", name}, {"role", role_text}, {"token", tokens.add(name, *role)}};
        } catch (const AuthError& e) {
          throw RpcError(jsonrpc::code::invalid_params, e.what());
        }
      },
      {"Add a token; the reply holds it, the only time it is shown", json::array({name_param("the new token's name"), role_param}),
       {{"name", "token"}, {"schema", {{"type", "object"}}}}});
  dispatcher.add(
      "token.revoke",
      [&tokens](const json& params, const jsonrpc::CallContext&) {
        const std::string name = jsonrpc::require_string(params, "name");
        if (!tokens.revoke(name)) {
          throw RpcError(jsonrpc::code::not_found, fmt::format("no token named '{}': call token.list", name));
        }
        return json{{"revoked", name}};
      },
      {"Revoke a token: requests carrying it are refused from now on", json::array({name_param("the token's name")}),
       {{"name", "revoked"}, {"schema", {{"type", "object"}}}}});
}

}  // namespace rheovane::daemon
