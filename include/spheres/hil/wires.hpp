// The HIL wires (docs/DESIGN.md §7, src/plant/hil/README.md): wire types and conversions
// (convert.hpp), participant, writers and readers (participant.hpp).
#pragma once

#include "spheres/hil/convert.hpp"
#include "spheres/hil/participant.hpp"
