"""Reference policies to test without training anything."""
