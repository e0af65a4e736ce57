"""The switched law of Section III-D as a user runs it: the static feedback u = K(x), the digital controller
with memory (Python and its C struct), and the static law's switching sets as solve_ivp events."""
