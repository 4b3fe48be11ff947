"""Materials: material files, supplier CSV import, measured-curve smoothing and gradients."""
