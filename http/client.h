// A small blocking HTTP client over libcurl easy handles, shared by the
// relief-worker daemon and the relief CLI's farm commands. Every request has
// a connect timeout and a total timeout; a transport failure (refused,
// timed out, reset) is status 0 with `error` set, never an exception.
#pragma once

#include <map>
#include <string>

namespace relief::http {

struct Response {
  long status = 0;    ///< HTTP status; 0 when no response arrived (see error)
  std::string error;  ///< curl's message when status is 0
  std::string body;
  std::map<std::string, std::string> headers;  ///< lower-case names, last value wins
  bool transport_failed() const { return status == 0; }
  bool ok() const { return status >= 200 && status < 300; }
  std::string header(const std::string& lower_name) const;
  /// The coordinator's JSON error body `{"error":{"code","message"}}`: its
  /// code ("" when the body is not one).
  std::string error_code() const;
  /// The error's message, or a summary of the status and body.
  std::string error_message() const;
};

struct Request {
  std::string method = "GET";  ///< GET, POST, DELETE, ...
  std::string url;
  std::string body;
  std::string content_type;  ///< sent when non-empty
  std::string accept;        ///< sent when non-empty
  std::string token;         ///< Authorization: Bearer <token> when non-empty
  long connect_timeout_ms = 3000;
  long timeout_ms = 30000;
  /// When non-empty the body is written to this file (status >= 200 < 300
  /// only) instead of Response::body.
  std::string output_file;
};

/// Performs one request on a fresh easy handle.
Response perform(const Request& r);

/// A base URL and a bearer token; paths are appended to the base.
class Client {
 public:
  Client(std::string base_url, std::string token);
  Response get(const std::string& path, long timeout_ms = 30000) const;
  Response post(const std::string& path, const std::string& body, const std::string& content_type,
                long timeout_ms = 30000) const;
  Response del(const std::string& path, long timeout_ms = 30000) const;
  /// GET into a file (written only on 2xx).
  Response download(const std::string& path, const std::string& file,
                    long timeout_ms = 300000) const;
  Request request(const std::string& method, const std::string& path) const;
  const std::string& base_url() const { return base_; }
  long connect_timeout_ms = 3000;

 private:
  std::string base_, token_;
};

}  // namespace relief::http
