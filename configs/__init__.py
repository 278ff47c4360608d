"""The shipped run configs, one per domain: ``pifuzz train --config lunar-lander`` reads ``lunar-lander.yaml``."""
