"""Campaign files: loading and validation, expansion to run specs, robustness sampling."""
