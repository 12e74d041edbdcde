// Private to spheres_gnc: ${...} expressions of maneuver tables, evaluated at load time with
// muparser (Debian's libmuparser-dev).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace spheres::sci::detail {

using Bindings = std::vector<std::pair<std::string, double>>;

/// Evaluates `expr` with the repeat variables in `bindings` and the constant pi (muparser's
/// functions sin, cos, sqrt, abs, min, max, ... and operators + - * / ^ are available). Throws
/// std::invalid_argument with muparser's message on a syntax error or an unknown name.
double evaluate(const std::string& expr, const Bindings& bindings);

/// A valid repeat variable: [A-Za-z_][A-Za-z0-9_]*, not a reserved name (pi, muparser's _pi, _e
/// and function names).
bool valid_variable(const std::string& name, std::string& why);

}  // namespace spheres::sci::detail
