"""The rrcsim command: model checks, Chapter 3 analysis, benchmarks, headless runs and graph
bring-up."""
