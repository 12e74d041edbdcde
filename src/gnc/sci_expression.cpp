#include "sci_expression.hpp"

#include <muParser.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>
#include <string>
#include "spheres/math/constants.hpp"

namespace spheres::sci::detail {
namespace {
const char* const kReserved[] = {"pi", "_pi", "_e", "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh",
                                 "tanh", "asinh", "acosh", "atanh", "log2", "log10", "log", "ln", "exp", "sqrt",
                                 "sign", "rint", "abs", "min", "max", "sum", "avg"};
}  // namespace

double evaluate(const std::string& expr, const Bindings& bindings) {
  try {
    mu::Parser p;
    p.DefineConst("pi", kPi);
    std::vector<double> values;
    values.reserve(bindings.size());
    for (const auto& [name, value] : bindings) {
      values.push_back(value);
      p.DefineVar(name, &values.back());
    }
    p.SetExpr(expr);
    // muparser evaluates "a, b" as two results and Eval() returns the last: "${1,5}" would fly a
    // gain of 5. A parameter is one number, so a top-level comma is an error (commas inside a
    // function call, min(1, 5), are arguments and give one result).
    int results = 0;
    const double* all = p.Eval(results);
    if (results != 1)
      throw std::invalid_argument("gives " + std::to_string(results) +
                                  " values separated by commas: an expression must give one number");
    const double x = all[0];
    if (!std::isfinite(x)) throw std::invalid_argument("the value is not a finite number");
    return x;
  } catch (const mu::Parser::exception_type& e) {
    throw std::invalid_argument(e.GetMsg());
  }
}

bool valid_variable(const std::string& name, std::string& why) {
  const bool ok = !name.empty() && (std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_') &&
                  std::all_of(name.begin(), name.end(),
                              [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
  if (!ok) {
    why = "'" + name + "' is not a variable name (letters, digits and '_', not starting with a digit)";
    return false;
  }
  for (const char* r : kReserved)
    if (name == r) {
      why = "'" + name + "' is reserved in expressions";
      return false;
    }
  return true;
}

}  // namespace spheres::sci::detail
