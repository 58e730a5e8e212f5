"""Logging a message whose severity is data (the loop classes' notes)."""
from __future__ import annotations


def log_at(logger, level: str, message: str) -> None:
    """Log ``message`` on an rclpy ``logger`` at ``level`` (``info``, ``warning``, else
    error). One call site per severity: rclpy ties a call site to the first severity it
    logs at."""
    if level == 'info':
        logger.info(message)
    elif level == 'warning':
        logger.warning(message)
    else:
        logger.error(message)
