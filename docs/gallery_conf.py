"""mkdocs-gallery's settings that the YAML cannot hold: the order of the examples."""

from pathlib import Path

ORDER = ["own_urdf.py", "robot_by_name.py", "task_circle.py", "own_loop.py",
         "own_controller.py", "mujoco_plant.py", "sweep.py"]


class ExampleOrder:
    """From a robot of one's own to a sweep; a script not listed comes last, by name."""

    def __call__(self, file: Path) -> tuple[int, str]:
        """The sort key of ``file``."""
        name = Path(file).name
        return (ORDER.index(name) if name in ORDER else len(ORDER), name)


conf = {"within_subsection_order": ExampleOrder}
