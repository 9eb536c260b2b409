"""Results written for people: the paper's figures, the verdicts, the README's generated blocks."""
