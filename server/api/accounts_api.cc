#include "server/api/accounts_api.h"

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "server/api/query_params.h"
#include "server/views/json_views.h"

namespace canary::server {

namespace http = boost::beast::http;
using Json = nlohmann::json;

HttpResponse AnswerAccountCall(AuthService& auth, const HttpRequest& request,
                               const ApiCall& call, Time now) {
  const unsigned v = request.version();
  const bool ka = request.keep_alive();
  const std::string query = QueryOf(request);
  // No body is an empty object (logout needs none).
  const Json body = IsStateChanging(request.method()) && !request.body().empty()
                        ? Json::parse(request.body(), nullptr, false)
                        : Json::object();
  if (body.is_discarded() || !body.is_object()) {
    return ErrorResponse(http::status::bad_request, "bad_json",
                         "the body must be a JSON object", v, ka);
  }
  const auto text = [&](const char* key) -> std::optional<std::string> {
    const auto it = body.find(key);
    if (it == body.end() || !it->is_string()) return std::nullopt;
    return it->get<std::string>();
  };
  const auto session_json = [&](const Identity& id) {
    return Json{{"user", id.user},
                {"role", RoleName(id.role)},
                {"csrf_token", id.csrf_token},
                {"expires", FormatIso8601(id.expires)}};
  };
  const auto status_error = [&](const Error& e) {
    http::status st = http::status::bad_request;
    if (e.code == "exists" || e.code == "last_admin")
      st = http::status::conflict;
    if (e.code == "not_found") st = http::status::not_found;
    if (e.code == "invalid") st = http::status::forbidden;
    if (e.code == "io_error" || e.code == "sqlite" || e.code == "crypto")
      st = http::status::service_unavailable;
    return ErrorResponse(st, e.code, e.message, v, ka);
  };
  switch (call.route->id) {
    case RouteId::kLogin: {
      const auto name = text("name");
      const auto password = text("password");
      if (!name || !password) {
        return ErrorResponse(http::status::bad_request, "bad_login",
                             "body must be {\"name\": ..., \"password\": ...}",
                             v, ka);
      }
      const LoginResult r = auth.Login(*name, *password, call.remote, now);
      switch (r.code) {
        case LoginResult::Code::kOk: {
          auto res = JsonResponse(http::status::ok,
                                  Dump(session_json(r.identity)), v, ka);
          res.set(http::field::set_cookie, auth.SessionCookieHeader(r.token));
          return res;
        }
        case LoginResult::Code::kInvalid:
          return ErrorResponse(http::status::unauthorized, "invalid_login",
                               r.message, v, ka);
        case LoginResult::Code::kLocked:
        case LoginResult::Code::kRateLimited: {
          auto res = ErrorResponse(
              http::status::too_many_requests,
              r.code == LoginResult::Code::kLocked ? "locked" : "rate_limited",
              r.message, v, ka);
          res.set(http::field::retry_after,
                  std::to_string(static_cast<int64_t>(r.retry_after_s)));
          return res;
        }
        case LoginResult::Code::kError:
          break;
      }
      return ErrorResponse(http::status::service_unavailable, "login_failed",
                           r.message, v, ka);
    }
    case RouteId::kLogout: {
      auth.Logout(*call.identity, call.remote, now);
      auto res = JsonResponse(http::status::ok, "{\"ok\":true}", v, ka);
      res.set(http::field::set_cookie, auth.ClearCookieHeader());
      return res;
    }
    case RouteId::kSession:
      return JsonResponse(http::status::ok, Dump(session_json(*call.identity)),
                          v, ka);
    case RouteId::kChangeOwnPassword: {
      const auto current = text("current");
      const auto replacement = text("new");
      if (!current || !replacement) {
        return ErrorResponse(http::status::bad_request, "bad_request",
                             "body must be {\"current\": ..., \"new\": ...}", v,
                             ka);
      }
      double retry_after_s = 0;
      auto s = auth.ChangeOwnPassword(*call.identity, *current, *replacement,
                                      call.remote, now, &retry_after_s);
      if (!s && s.error().code == "rate_limited") {
        auto res = ErrorResponse(http::status::too_many_requests,
                                 s.error().code, s.error().message, v, ka);
        res.set(http::field::retry_after,
                std::to_string(static_cast<int64_t>(retry_after_s)));
        return res;
      }
      if (!s) return status_error(s.error());
      return JsonResponse(http::status::ok, "{\"ok\":true}", v, ka);
    }
    case RouteId::kUsers: {
      auto users = auth.ListUsers(now);
      if (!users) return status_error(users.error());
      Json arr = Json::array();
      for (const auto& u : *users) arr.push_back(UserJson(u, now));
      return JsonResponse(http::status::ok, Dump({{"users", std::move(arr)}}),
                          v, ka);
    }
    case RouteId::kCreateUser: {
      const auto name = text("name");
      const auto password = text("password");
      const auto role = ParseRole(text("role").value_or(""));
      if (!name || !password || !role) {
        return ErrorResponse(http::status::bad_request, "bad_request",
                             "body must be {\"name\": ..., \"role\": "
                             "viewer|operator|admin, \"password\": ...}",
                             v, ka);
      }
      auto s = auth.CreateUser(*name, *role, *password, call.actor(), now);
      if (!s) return status_error(s.error());
      return JsonResponse(http::status::created,
                          Dump({{"name", *name}, {"role", RoleName(*role)}}), v,
                          ka);
    }
    case RouteId::kChangeUser: {
      UserChange change;
      if (body.contains("role")) {
        change.role = ParseRole(text("role").value_or(""));
        if (!change.role) {
          return ErrorResponse(http::status::bad_request, "bad_role",
                               "role must be viewer, operator or admin", v, ka);
        }
      }
      if (body.contains("disabled")) {
        if (!body["disabled"].is_boolean()) {
          return ErrorResponse(http::status::bad_request, "bad_request",
                               "disabled must be true or false", v, ka);
        }
        change.disabled = body["disabled"].get<bool>();
      }
      if (body.contains("password")) {
        change.password = text("password");
        if (!change.password) {
          return ErrorResponse(http::status::bad_request, "bad_request",
                               "password must be a string", v, ka);
        }
      }
      change.unlock = body.value("unlock", false) == true;
      auto s = auth.ChangeUser(call.params.at(0), change, call.actor(), now);
      if (!s) return status_error(s.error());
      return JsonResponse(http::status::ok, "{\"ok\":true}", v, ka);
    }
    case RouteId::kAudit: {
      bool bad = false;
      const int64_t limit = QueryInt(query, "limit", &bad).value_or(100);
      const int64_t offset = QueryInt(query, "offset", &bad).value_or(0);
      const std::string action = QueryString(query, "action");
      if (bad || limit < 1 || limit > 1000 || action.size() > 32 ||
          action.find_first_not_of("abcdefghijklmnopqrstuvwxyz_") !=
              std::string::npos) {
        return ErrorResponse(http::status::bad_request, "bad_parameter",
                             "limit must be 1..1000, offset >= 0, action a "
                             "lower-case name",
                             v, ka);
      }
      auto entries = auth.ListAudit(action, limit, offset);
      auto total = auth.CountAudit(action);
      if (!entries) return status_error(entries.error());
      if (!total) return status_error(total.error());
      Json arr = Json::array();
      for (const auto& a : *entries) arr.push_back(AuditJson(a));
      return JsonResponse(http::status::ok,
                          Dump({{"entries", std::move(arr)},
                                {"total", *total},
                                {"limit", limit},
                                {"offset", offset}}),
                          v, ka);
    }
    default:
      break;
  }
  return ErrorResponse(http::status::internal_server_error, "internal",
                       "no account handler for this route", v, ka);
}

}  // namespace canary::server
