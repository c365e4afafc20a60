"""Test doubles of the outermost SDK objects, and only those: ur_rtde's interfaces (``fake_rtde``) and
the Dynamixel port (``fake_dynamixel``). Everything above them in a test is the real code."""
