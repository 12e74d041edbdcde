// libFuzzer target: the text of a table's ${...} expression, evaluated as the table loader does
// (sci::detail::evaluate, muparser) with two repeat variables bound, and checked as a repeat
// variable name (detail::valid_variable). evaluate() documents std::invalid_argument for every
// bad expression; anything else is a finding.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "sci_expression.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  static const spheres::sci::detail::Bindings bindings = {{"i", 2.0}, {"angle", -0.75}};
  try {
    (void)spheres::sci::detail::evaluate(text, bindings);
  } catch (const std::invalid_argument&) {
  }
  std::string why;
  (void)spheres::sci::detail::valid_variable(text, why);
  return 0;
}
