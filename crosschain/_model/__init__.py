"""The cross-chained system (1) itself: its field and brackets, the figure-8 coordinates (13)-(17) and their
inverse (Lemma 1), the mu-dynamics (26), the exact flow under a held input, and quaternion arithmetic."""
