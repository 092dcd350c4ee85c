"""Builders shared by several test folders."""
