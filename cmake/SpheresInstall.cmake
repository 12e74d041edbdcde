# Install rules and the CMake package config (the module authoring kit). Filled by the SCI issue.
