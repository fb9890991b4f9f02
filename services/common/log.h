// Structured logs: one JSON object per line on stderr.
//   {"ts":"2026-12-13T18:00:00.123Z","level":"info","logger":"gateway","msg":"listening","port":50051}
// Thread-safe (one write(2) per line).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace ambulo::services {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

// A field value: string, integer, floating point or boolean.
using LogValue = std::variant<std::string, std::int64_t, double, bool>;
using LogField = std::pair<std::string_view, LogValue>;

// Process-wide settings; call once from main.
void SetLogName(std::string logger);
void SetLogLevel(LogLevel level);
// "debug" | "info" | "warn" | "error"; false on an unknown name.
bool SetLogLevel(std::string_view name);

void Log(LogLevel level, std::string_view msg, std::initializer_list<LogField> fields = {});
inline void LogDebug(std::string_view m, std::initializer_list<LogField> f = {}) { Log(LogLevel::kDebug, m, f); }
inline void LogInfo(std::string_view m, std::initializer_list<LogField> f = {}) { Log(LogLevel::kInfo, m, f); }
inline void LogWarn(std::string_view m, std::initializer_list<LogField> f = {}) { Log(LogLevel::kWarn, m, f); }
inline void LogError(std::string_view m, std::initializer_list<LogField> f = {}) { Log(LogLevel::kError, m, f); }

// JSON string escaping (RFC 8259), shared with other small JSON writers.
std::string JsonEscape(std::string_view s);

}  // namespace ambulo::services
