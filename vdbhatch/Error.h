/// @file Error.h
/// @brief The one exception type of the toolkit: a message a user can act on, and what kind of
/// failure it is, so the programs map it to a documented exit code.
#pragma once

#include <stdexcept>
#include <string>

namespace vdbhatch {

/// Exit codes of the programs, one per kind of failure (docs/INPUT.md: errors and exit codes).
enum class ErrorKind {
    Usage = 2,     ///< wrong options or arguments
    Input = 3,     ///< a file is missing, unreadable, malformed or not what was asked for
    Output = 4,    ///< an output cannot be written
    Internal = 5,  ///< a bug or an unexpected library failure
};

class Error : public std::runtime_error {
public:
    Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), mKind(kind) {}
    ErrorKind kind() const { return mKind; }
    int exitCode() const { return static_cast<int>(mKind); }

private:
    ErrorKind mKind;
};

/// Shorthands that keep the call sites short: `throw inputError(path + ": truncated")`.
inline Error usageError(const std::string& m) { return Error(ErrorKind::Usage, m); }
inline Error inputError(const std::string& m) { return Error(ErrorKind::Input, m); }
inline Error outputError(const std::string& m) { return Error(ErrorKind::Output, m); }

}  // namespace vdbhatch
