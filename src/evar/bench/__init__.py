"""Throughput benchmarks behind ``evar bench``; each returns a JSON-ready dict."""
