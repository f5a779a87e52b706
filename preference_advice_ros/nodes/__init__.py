"""Thin rclpy adapters: convert messages, call the core, convert back."""
