# Loads report.html in headless Chromium (Debian package chromium, listed in
# scripts/packages/reports.txt). Label `chromium`: `ctest -LE chromium` skips it.
find_package(PNG REQUIRED)
atc_add_tests_in_dir(DEPS atc::reports atc_reports_test_utils PNG::PNG LABELS chromium LIGHT)
