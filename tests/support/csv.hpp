// A CSV file as rows of cells (no quoting: the files tests read here have none); a line that ends
// in a comma has an empty last cell.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace spheres::test {

inline std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace spheres::test
