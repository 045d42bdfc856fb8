"""End-to-end studies (they may import every other layer)."""
