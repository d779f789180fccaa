"""The humanoid model files, installed as package data of rwalk_drake (rwalk_drake.models)."""
