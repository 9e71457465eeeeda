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
  std::string b = body.substr(0, 200);
  return "HTTP " + std::to_string(status) + (b.empty() ? "" : ": " + b);
}

Response perform(const Request& r) {
  global_init();
  Response resp;
  std::unique_ptr<CURL, decltype(&curl_easy_cleanup)> h(curl_easy_init(), curl_easy_cleanup);
  if (!h) {
    resp.error = "curl_easy_init failed";
    return resp;
  }
  CURL* c = h.get();
  char errbuf[CURL_ERROR_SIZE] = {0};
  curl_easy_setopt(c, CURLOPT_URL, r.url.c_str());
  curl_easy_setopt(c, CURLOPT_ERRORBUFFER, errbuf);
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);  // threads + timeouts: no SIGALRM
  curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT_MS, r.connect_timeout_ms);
  curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, r.timeout_ms);
  curl_easy_setopt(c, CURLOPT_FOLLOWLOCATION, 0L);
  curl_easy_setopt(c, CURLOPT_ACCEPT_ENCODING, "");  // whatever libcurl decodes
  curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, write_header);
  curl_easy_setopt(c, CURLOPT_HEADERDATA, &resp.headers);

  struct curl_slist* hdrs = nullptr;
  std::string auth, ctype, accept;
  if (!r.token.empty()) {
    auth = "Authorization: Bearer " + r.token;
    hdrs = curl_slist_append(hdrs, auth.c_str());
  }
  if (!r.content_type.empty()) {
    ctype = "Content-Type: " + r.content_type;
    hdrs = curl_slist_append(hdrs, ctype.c_str());
  }
  if (!r.accept.empty()) {
    accept = "Accept: " + r.accept;
    hdrs = curl_slist_append(hdrs, accept.c_str());
  }
  hdrs = curl_slist_append(hdrs, "Expect:");  // no 100-continue round trip
  std::unique_ptr<curl_slist, decltype(&curl_slist_free_all)> hguard(hdrs, curl_slist_free_all);
  curl_easy_setopt(c, CURLOPT_HTTPHEADER, hdrs);

  if (r.method == "GET") {
    curl_easy_setopt(c, CURLOPT_HTTPGET, 1L);
  } else if (r.method == "POST") {
    curl_easy_setopt(c, CURLOPT_POST, 1L);
    curl_easy_setopt(c, CURLOPT_POSTFIELDS, r.body.data());
    curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(r.body.size()));
  } else {
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, r.method.c_str());
    if (!r.body.empty()) {
      curl_easy_setopt(c, CURLOPT_POSTFIELDS, r.body.data());
      curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(r.body.size()));
    }
  }

  // A download goes to a temporary file that replaces the target only on 2xx.
  std::FILE* f = nullptr;
  std::string tmp;
  if (!r.output_file.empty()) {
    tmp = r.output_file + ".part";
    f = std::fopen(tmp.c_str(), "wb");
    if (!f) {
      resp.error = "cannot write " + tmp;
      return resp;
    }
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, write_file);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, f);
  } else {
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, write_string);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, &resp.body);
  }

  CURLcode rc = curl_easy_perform(c);
  if (rc != CURLE_OK) {
    resp.status = 0;
    resp.error = errbuf[0] ? errbuf : curl_easy_strerror(rc);
  } else {
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &resp.status);
  }
  if (f) {
    bool write_ok = std::fclose(f) == 0;
    if (resp.ok() && write_ok) {
      if (std::rename(tmp.c_str(), r.output_file.c_str()) != 0) {
        resp.status = 0;
        resp.error = "cannot rename " + tmp;
      }
    } else {
      // An error body went to the file: read it back for the message.
      if (std::FILE* in = std::fopen(tmp.c_str(), "rb")) {
        char buf[4096];
        size_t n = std::fread(buf, 1, sizeof buf, in);
        resp.body.assign(buf, n);
        std::fclose(in);
      }
      std::remove(tmp.c_str());
      if (resp.ok() && !write_ok) {
        resp.status = 0;
        resp.error = "cannot write " + r.output_file;
      }
    }
  }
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
