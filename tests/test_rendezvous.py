"""The rendezvous: robots and teleoperators of one process meet whichever connects first."""

import gc

from lerobot_ff import rendezvous


class Robot:
    """Stands for any robot: the rendezvous only passes it on."""


class Teleoperator:
    def __init__(self):
        self.met: list[tuple[Robot, bool]] = []

    def meet(self, robot, stream: bool) -> None:
        self.met.append((robot, stream))


def test_a_robot_joining_meets_the_connected_teleoperators_and_the_reverse():
    early, robot, late = Teleoperator(), Robot(), Teleoperator()
    rendezvous.join_teleoperator(early)
    rendezvous.join_robot(robot, stream=True)
    rendezvous.join_teleoperator(late)
    try:
        assert early.met == [(robot, True)]
        assert late.met == [(robot, True)]
        assert rendezvous.robots()[-1] is robot
        assert rendezvous.teleoperators()[-2:] == [early, late]
    finally:
        for device in (early, robot, late):
            rendezvous.leave(device)
    assert robot not in rendezvous.robots() and early not in rendezvous.teleoperators()


def test_a_teleoperator_meets_every_connected_robot_oldest_first_and_not_those_that_left():
    first, second, gone = Robot(), Robot(), Robot()
    for robot in (first, gone, second):
        rendezvous.join_robot(robot)
    rendezvous.leave(gone)
    teleop = Teleoperator()
    rendezvous.join_teleoperator(teleop)
    try:
        met = [robot for robot, _ in teleop.met]
        assert gone not in met and met.index(first) < met.index(second)
        assert teleop.met[-1] == (second, False)
    finally:
        for device in (first, second, teleop):
            rendezvous.leave(device)


def test_joining_twice_is_one_entry_and_a_dropped_device_leaves_by_itself():
    robot = Robot()
    rendezvous.join_robot(robot)
    rendezvous.join_robot(robot, stream=True)
    teleop = Teleoperator()
    rendezvous.join_teleoperator(teleop)
    assert [r for r, _ in teleop.met].count(robot) == 1 and (robot, True) in teleop.met
    rendezvous.leave(teleop)
    count = len(rendezvous.robots())
    del robot, teleop  # the last references
    gc.collect()
    assert len(rendezvous.robots()) == count - 1
    rendezvous.leave(object())  # unknown: nothing happens
