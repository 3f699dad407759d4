"""What tests import: CLI runners, composed configs, hand-written group actions."""
