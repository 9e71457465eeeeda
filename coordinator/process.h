// The relief-coordinator process around the library: the --listen address,
// the bearer tokens and the rule that refuses to serve off loopback without
// them, and the run until SIGTERM or SIGINT. main.cpp parses the flags and
// calls these in order.
#pragma once

#include <stdexcept>
#include <string>

#include "coordinator/coordinator.h"
#include "coordinator/server.h"

namespace relief::coordinator {

/// A command-line mistake; the binary prints it and exits with status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// HOST:PORT (an IPv6 host in brackets) into sopt.host and sopt.port;
/// throws UsageError when it is not one.
void parse_listen(const std::string& listen, ServerOptions& sopt);

/// The token given on the command line, else the environment variable's
/// value, else empty (that side's auth off).
std::string token_or_env(const std::string& flag_value, const char* env_var);

/// Throws UsageError when a token is missing and the host is not loopback,
/// unless `insecure`; logs a warning for each side whose auth is off.
void check_auth(const ServerOptions& sopt, bool insecure);

/// Opens the store, serves until SIGTERM or SIGINT, then stops cleanly.
/// Call it before starting any thread of one's own: it blocks the signals
/// for the whole process so only it receives them. Throws what the
/// Coordinator or the Server throws.
void serve_until_signal(const Options& opt, const ServerOptions& sopt);

}  // namespace relief::coordinator
