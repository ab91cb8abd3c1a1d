"""Integrations with other frameworks (Gymnasium); they sit above simulation and scenarios, and no
lower layer imports them."""
