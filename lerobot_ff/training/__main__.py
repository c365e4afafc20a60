"""``python -m lerobot_ff.training ARGS``: stock ``lerobot-train ARGS`` with the dataset's frames
served from memory (:func:`lerobot_ff.training.frames_in_memory`)."""

from lerobot_ff.training.frames import frames_in_memory


def main() -> None:
    with frames_in_memory():
        from lerobot.scripts import lerobot_train

        lerobot_train.main()


if __name__ == "__main__":
    main()
