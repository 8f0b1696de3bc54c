# atc_reports: `atc report DIR` turns an experiment's results.json into a
# self-contained HTML report, paper tables (Markdown, CSV, LaTeX) and figures
# rendered by gnuplot (a subprocess). Input contract: reports/README.md.
find_package(nlohmann_json REQUIRED)
atc_add_library(reports DEPS atc::core atc::datasets atc::eval PRIVATE_DEPS nlohmann_json::nlohmann_json)
