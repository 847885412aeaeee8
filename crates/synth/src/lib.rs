//! Synthetic clothed people: garments from templates, XPBD cloth simulation on the posed body, ground-truth renders.
