"""Supplier material sign-off: a policy of criteria evaluated on a sign-off campaign.

Split by stage, each module importing only the ones before it:
``policy`` (criterion and policy definitions, loading a policy file), ``gradients``
(gradient criteria judged on the material's smoothed curve with its confidence band),
``explain`` (one sentence per criterion of why, in physical terms), ``probability``
(probability criteria: the share of runs outside a limit, bounded by Clopper-Pearson),
``evaluate`` (``evaluate_policy``, a pure function of a results table) and ``orchestrate``
(``run_signoff``: run the sign-off campaign with the material under test added and
evaluate the policy on its archive). Regression tolerances, read from the same policy file,
live on the regression side (``clutch_judder.signoff.tolerances``).
"""
