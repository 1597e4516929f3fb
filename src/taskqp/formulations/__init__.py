"""Formulations: how a stack becomes a joint velocity."""
