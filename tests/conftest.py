"""MuJoCo reads MUJOCO_GL at its first import: choose the backend before any test imports it."""

from cddr_mj.rendering import select_backend

GL_BACKEND = select_backend()
