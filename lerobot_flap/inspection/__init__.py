"""Looking at a trained FLAP checkpoint: plan figures, t-SNE of the representation, offline diagnostics."""
