"""Campaign files: loading and validation, expansion to run specs, robustness sampling.

``expand.load_campaign`` is the entry point; ``spec`` holds what it returns (``Campaign``,
``RunSpec``), ``schema`` the file's keys and value rules as ``inputs.fields.Spec`` s.
"""
