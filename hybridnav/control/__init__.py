"""Reactive control modules: target reaching, obstacle avoidance, command fusion."""
