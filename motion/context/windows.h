// Session observations -> context windows: the one place that decides what a window sees, shared
// by the offline CLI (`ambulo train/eval context`) and ContextService, so both give the same
// numbers on the same session.
//
// A window [start_s, end_s) gets the mean fingerprint of the Wi-Fi scans whose t falls in it
// (AggregateScans), the mean of the audio rows whose t falls in it, and the local time of day at
// its midpoint from a caller-supplied function (time zones need the system's tz database, which
// this pure library does not read). Time runs in s since the session start.
#pragma once

#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "motion/context/types.h"
#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::motion::context {

// Local time of day at `session_time_s` (s since the session start); nullopt when the session has
// no real clock (the time member then abstains).
using LocalTimeFn = std::function<std::optional<TimeOfDay>(double session_time_s)>;

// Checks the streams a window reads: Wi-Fi rows with finite, non-decreasing t, a non-empty BSSID
// and a finite RSSI; audio with unique non-empty names, finite non-decreasing t and finite values
// ("audio row 4 (t = 240 s): feature 'avg_power' is missing (NaN)"). INVALID_ARGUMENT otherwise;
// `what` prefixes the message (e.g. "observations").
Status ValidateContextStreams(std::span<const WifiObservation> wifi, const AudioFeatures* audio,
                              const std::string& what);

// Fills `window.wifi` and `window.audio` from the rows in [window.start_s, window.end_s); leaves
// them empty (nullopt) when no row falls inside. `wifi` and `audio` must be sorted by t
// (ValidateContextStreams). INVALID_ARGUMENT from AggregateScans (duplicate BSSID in one scan).
Status GatherObservations(std::span<const WifiObservation> wifi, const AudioFeatures* audio,
                          ContextWindow& window);

// Cuts [start_s, end_s) into consecutive windows of `window_s` (the last one may be shorter);
// an empty span (end <= start) gives one window of 1 ms. window_s <= 0 means 60 s.
std::vector<std::pair<double, double>> CutSpan(double start_s, double end_s, double window_s);

// One session's labelled intervals cut into windows (CutSpan per label, labels in start order),
// appended to `out` with sequence id `sequence`. Labels with an empty context are skipped when
// `labelled_only`, else labelled kUnknownContext. `out.audio_names` must already equal the
// session's audio names when it has audio.
Status AppendLabelledWindows(const Session& session, int sequence, double window_s,
                             bool labelled_only, const LocalTimeFn& time_of, ContextData& out);

// The span [start_s, end_s) of one session cut into unlabelled windows, appended to `out`.
Status AppendSpanWindows(const Session& session, int sequence, double start_s, double end_s,
                         double window_s, const LocalTimeFn& time_of, ContextData& out);

// The end of the time covered by a session's Wi-Fi and audio rows: the last row's t + 1 ms (so
// that [0, end) includes it), in s since the start; 0 when it has none.
double ObservationsEnd(const Session& session);

}  // namespace ambulo::motion::context
