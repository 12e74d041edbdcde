// Fixture for test_names_have_no_leading_dash_catches_one (never compiled): a name Catch would
// read as an option when CTest runs it.
TEST_CASE("--set is not a test name", "[fixture]") {}
