"""The experiment runners' tests run whole graphs: ``ros_env`` (tests/conftest.py) gives each its
own ROS domain and the DDS rule; MuJoCo renders with EGL (the venv's start-up default)."""
