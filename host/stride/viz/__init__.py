"""Displays of what the controller sees: log plots (matplotlib), the live terminal
dashboard (rich) and the colouring of rendered robots."""
