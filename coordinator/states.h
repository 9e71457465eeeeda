// The states of the coordinator's jobs, tiles, leases and workers, and the one
// table per type that spells each state as the store's `state` columns and the
// HTTP API write it ("queued", "leased", "live", ...). Those strings are part
// of the on-disk format and of the API: an existing data directory must keep
// reading, so a name here never changes.
#pragma once

#include <array>
#include <optional>
#include <string_view>
#include <utility>

namespace relief::coordinator {

/// A job's life: queued until its first lease, running until every tile is
/// done (done), one tile is past its retry limits (failed) or a client
/// cancels it (cancelled).
enum class JobState { kQueued, kRunning, kDone, kFailed, kCancelled };

/// A tile waits (queued), is held by a live lease (leased), or has ended:
/// its result accepted (done), past its retry limits (failed), or its job
/// stopped before it was rendered (cancelled).
enum class TileState { kQueued, kLeased, kDone, kFailed, kCancelled };

/// A lease is live until its worker posts a result (done), reports a failure
/// (failed), gives it back (released), misses its deadline (expired), or the
/// coordinator withdraws it because the work is no longer wanted (cancelled).
enum class LeaseState { kLive, kDone, kFailed, kReleased, kExpired, kCancelled };

/// A registered worker is alive until it deregisters (gone).
enum class WorkerState { kAlive, kGone };

namespace detail {

template <class State, std::size_t N>
using StateNames = std::array<std::pair<State, std::string_view>, N>;

inline constexpr StateNames<JobState, 5> kJobStateNames = {{{JobState::kQueued, "queued"},
                                                            {JobState::kRunning, "running"},
                                                            {JobState::kDone, "done"},
                                                            {JobState::kFailed, "failed"},
                                                            {JobState::kCancelled, "cancelled"}}};
inline constexpr StateNames<TileState, 5> kTileStateNames = {
    {{TileState::kQueued, "queued"},
     {TileState::kLeased, "leased"},
     {TileState::kDone, "done"},
     {TileState::kFailed, "failed"},
     {TileState::kCancelled, "cancelled"}}};
inline constexpr StateNames<LeaseState, 6> kLeaseStateNames = {
    {{LeaseState::kLive, "live"},
     {LeaseState::kDone, "done"},
     {LeaseState::kFailed, "failed"},
     {LeaseState::kReleased, "released"},
     {LeaseState::kExpired, "expired"},
     {LeaseState::kCancelled, "cancelled"}}};
inline constexpr StateNames<WorkerState, 2> kWorkerStateNames = {
    {{WorkerState::kAlive, "alive"}, {WorkerState::kGone, "gone"}}};

template <class State, std::size_t N>
constexpr std::string_view name_in(const StateNames<State, N>& names, State s) {
  for (const auto& [state, name] : names)
    if (state == s) return name;
  return {};  // unreachable: every enumerator has its name above
}

template <class State, std::size_t N>
constexpr std::optional<State> state_in(const StateNames<State, N>& names, std::string_view text) {
  for (const auto& [state, name] : names)
    if (name == text) return state;
  return std::nullopt;
}

template <class State>
struct StateTraits;
template <>
struct StateTraits<JobState> {
  static constexpr const auto& kNames = kJobStateNames;
};
template <>
struct StateTraits<TileState> {
  static constexpr const auto& kNames = kTileStateNames;
};
template <>
struct StateTraits<LeaseState> {
  static constexpr const auto& kNames = kLeaseStateNames;
};
template <>
struct StateTraits<WorkerState> {
  static constexpr const auto& kNames = kWorkerStateNames;
};

}  // namespace detail

/// The state's name as the store and the HTTP API spell it.
constexpr std::string_view to_string(JobState s) {
  return detail::name_in(detail::kJobStateNames, s);
}
constexpr std::string_view to_string(TileState s) {
  return detail::name_in(detail::kTileStateNames, s);
}
constexpr std::string_view to_string(LeaseState s) {
  return detail::name_in(detail::kLeaseStateNames, s);
}
constexpr std::string_view to_string(WorkerState s) {
  return detail::name_in(detail::kWorkerStateNames, s);
}

/// The state a name spells (to_string's inverse); nullopt for any other text.
template <class State>
constexpr std::optional<State> parse_state(std::string_view text) {
  return detail::state_in(detail::StateTraits<State>::kNames, text);
}

/// Every state of the type, in declaration order (metrics report each one).
template <class State>
constexpr auto all_states() {
  std::array<State, detail::StateTraits<State>::kNames.size()> out{};
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = detail::StateTraits<State>::kNames[i].first;
  return out;
}

/// Queued and running jobs still want their tiles rendered.
constexpr bool is_active(JobState s) { return s == JobState::kQueued || s == JobState::kRunning; }

}  // namespace relief::coordinator
