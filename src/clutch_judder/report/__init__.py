"""The HTML reports: campaign, one run, sign-off, measured launch; their figures and sections."""
