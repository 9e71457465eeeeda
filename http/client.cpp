// The libcurl client (client.h): one easy handle per request.
#include "http/client.h"

#include <curl/curl.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>

namespace relief::http {
namespace {

// curl_global_init is not thread-safe; run it once before the first handle.
void global_init() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

size_t write_string(char* ptr, size_t size, size_t n, void* user) {
  static_cast<std::string*>(user)->append(ptr, size * n);
  return size * n;
}

size_t write_file(char* ptr, size_t size, size_t n, void* user) {
  return std::fwrite(ptr, size, n, static_cast<std::FILE*>(user)) * size;
}

size_t write_header(char* ptr, size_t size, size_t n, void* user) {
  auto* h = static_cast<std::map<std::string, std::string>*>(user);
  std::string line(ptr, size * n);
  auto colon = line.find(':');
  if (colon != std::string::npos) {
    std::string name = line.substr(0, colon);
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    std::string value = line.substr(colon + 1);
    auto b = value.find_first_not_of(" \t");
    auto e = value.find_last_not_of(" \t\r\n");
    (*h)[name] = b == std::string::npos ? "" : value.substr(b, e - b + 1);
  }
  return size * n;
}

using EasyHandle = std::unique_ptr<CURL, decltype(&curl_easy_cleanup)>;
using HeaderList = std::unique_ptr<curl_slist, decltype(&curl_slist_free_all)>;

/// How much of an error body a failed download reads back for its message.
constexpr std::size_t kErrorBodyBytes = 4096;
/// How much of a body that is not a JSON error goes into error_message().
constexpr std::size_t kBodySummaryChars = 200;

/// Timeouts, redirects, encodings, and where curl puts its error text and
/// the response headers.
void set_transport_options(CURL* c, const Request& r, char* errbuf, Response& resp) {
  curl_easy_setopt(c, CURLOPT_URL, r.url.c_str());
  curl_easy_setopt(c, CURLOPT_ERRORBUFFER, errbuf);
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);  // threads + timeouts: no SIGALRM
  curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT_MS, r.connect_timeout_ms);
  curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, r.timeout_ms);
  curl_easy_setopt(c, CURLOPT_FOLLOWLOCATION, 0L);
  curl_easy_setopt(c, CURLOPT_ACCEPT_ENCODING, "");  // whatever libcurl decodes
  curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, write_header);
  curl_easy_setopt(c, CURLOPT_HEADERDATA, &resp.headers);
}

/// The bearer token, content type and accept headers the request asks for
/// (curl copies each line).
HeaderList request_headers(const Request& r) {
  struct curl_slist* hdrs = nullptr;
  if (!r.token.empty()) {
    std::string auth = "Authorization: Bearer " + r.token;
    hdrs = curl_slist_append(hdrs, auth.c_str());
  }
  if (!r.content_type.empty()) {
    std::string ctype = "Content-Type: " + r.content_type;
    hdrs = curl_slist_append(hdrs, ctype.c_str());
  }
  if (!r.accept.empty()) {
    std::string accept = "Accept: " + r.accept;
    hdrs = curl_slist_append(hdrs, accept.c_str());
  }
  hdrs = curl_slist_append(hdrs, "Expect:");  // no 100-continue round trip
  return HeaderList(hdrs, curl_slist_free_all);
}

void set_body(CURL* c, const std::string& body) {
  curl_easy_setopt(c, CURLOPT_POSTFIELDS, body.data());
  curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(body.size()));
}

/// GET and POST by name; any other method as a custom request, with its body
/// when it has one.
void set_method_and_body(CURL* c, const Request& r) {
  if (r.method == "GET") {
    curl_easy_setopt(c, CURLOPT_HTTPGET, 1L);
  } else if (r.method == "POST") {
    curl_easy_setopt(c, CURLOPT_POST, 1L);
    set_body(c, r.body);
  } else {
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, r.method.c_str());
    if (!r.body.empty()) set_body(c, r.body);
  }
}

/// A download in progress: the body goes to `temp_path`, which replaces the
/// target only on 2xx.
struct Download {
  std::string temp_path;
  std::FILE* file = nullptr;
};

/// Points the response body at Response::body, or for a download at a fresh
/// temporary file. False (with resp.error set) when that file cannot be
/// created.
bool open_body_sink(CURL* c, const Request& r, Response& resp, Download& dl) {
  if (r.output_file.empty()) {
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, write_string);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, &resp.body);
    return true;
  }
  dl.temp_path = r.output_file + ".part";
  dl.file = std::fopen(dl.temp_path.c_str(), "wb");
  if (!dl.file) {
    resp.error = "cannot write " + dl.temp_path;
    return false;
  }
  curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, write_file);
  curl_easy_setopt(c, CURLOPT_WRITEDATA, dl.file);
  return true;
}

/// Runs the request: the status, or status 0 and curl's message.
void transfer(CURL* c, const char* errbuf, Response& resp) {
  CURLcode rc = curl_easy_perform(c);
  if (rc != CURLE_OK) {
    resp.status = 0;
    resp.error = errbuf[0] ? errbuf : curl_easy_strerror(rc);
  } else {
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &resp.status);
  }
}

/// Closes the temporary file and moves it over the target on 2xx; otherwise
/// reads the error body back for the message and removes the file.
void finish_download(const Request& r, Download& dl, Response& resp) {
  bool write_ok = std::fclose(dl.file) == 0;
  dl.file = nullptr;
  if (resp.ok() && write_ok) {
    if (std::rename(dl.temp_path.c_str(), r.output_file.c_str()) != 0) {
      resp.status = 0;
      resp.error = "cannot rename " + dl.temp_path;
    }
    return;
  }
  // An error body went to the file: read it back for the message.
  if (std::FILE* in = std::fopen(dl.temp_path.c_str(), "rb")) {
    char buf[kErrorBodyBytes];
    size_t n = std::fread(buf, 1, sizeof buf, in);
    resp.body.assign(buf, n);
    std::fclose(in);
  }
  std::remove(dl.temp_path.c_str());
  if (resp.ok() && !write_ok) {
    resp.status = 0;
    resp.error = "cannot write " + r.output_file;
  }
}

}  // namespace

std::string Response::header(const std::string& lower_name) const {
  auto it = headers.find(lower_name);
  return it == headers.end() ? "" : it->second;
}

std::string Response::error_code() const {
  auto j = nlohmann::json::parse(body, nullptr, false);
  if (j.is_object() && j.contains("error") && j["error"].is_object() &&
      j["error"].contains("code") && j["error"]["code"].is_string())
    return j["error"]["code"].get<std::string>();
  return "";
}

std::string Response::error_message() const {
  if (status == 0) return error.empty() ? "no response" : error;
  auto j = nlohmann::json::parse(body, nullptr, false);
  if (j.is_object() && j.contains("error") && j["error"].is_object()) {
    const auto& e = j["error"];
    std::string code = e.value("code", std::string());
    std::string msg = e.value("message", std::string());
    return "HTTP " + std::to_string(status) + (code.empty() ? "" : " " + code) +
           (msg.empty() ? "" : ": " + msg);
  }
  std::string b = body.substr(0, kBodySummaryChars);
  return "HTTP " + std::to_string(status) + (b.empty() ? "" : ": " + b);
}

Response perform(const Request& r) {
  global_init();
  Response resp;
  EasyHandle h(curl_easy_init(), curl_easy_cleanup);
  if (!h) {
    resp.error = "curl_easy_init failed";
    return resp;
  }
  CURL* c = h.get();
  char errbuf[CURL_ERROR_SIZE] = {0};
  set_transport_options(c, r, errbuf, resp);
  HeaderList hdrs = request_headers(r);
  curl_easy_setopt(c, CURLOPT_HTTPHEADER, hdrs.get());
  set_method_and_body(c, r);
  Download dl;
  if (!open_body_sink(c, r, resp, dl)) return resp;
  transfer(c, errbuf, resp);
  if (dl.file) finish_download(r, dl, resp);
  return resp;
}

Client::Client(std::string base_url, std::string token)
    : base_(std::move(base_url)), token_(std::move(token)) {
  while (!base_.empty() && base_.back() == '/') base_.pop_back();
}

Request Client::request(const std::string& method, const std::string& path) const {
  Request r;
  r.method = method;
  r.url = base_ + path;
  r.token = token_;
  r.connect_timeout_ms = connect_timeout_ms;
  return r;
}

Response Client::get(const std::string& path, long timeout_ms) const {
  Request r = request("GET", path);
  r.timeout_ms = timeout_ms;
  return perform(r);
}

Response Client::post(const std::string& path, const std::string& body,
                      const std::string& content_type, long timeout_ms) const {
  Request r = request("POST", path);
  r.body = body;
  r.content_type = content_type;
  r.timeout_ms = timeout_ms;
  return perform(r);
}

Response Client::del(const std::string& path, long timeout_ms) const {
  Request r = request("DELETE", path);
  r.timeout_ms = timeout_ms;
  return perform(r);
}

Response Client::download(const std::string& path, const std::string& file, long timeout_ms) const {
  Request r = request("GET", path);
  r.output_file = file;
  r.timeout_ms = timeout_ms;
  return perform(r);
}

}  // namespace relief::http
