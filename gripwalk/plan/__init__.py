"""The walk planned before the loop: gait, swing paths, footholds, joint targets.

- :mod:`~gripwalk.plan.gait`, :mod:`~gripwalk.plan.gait_files`: the crawl gait's
  timing, and gaits saved to files;
- :mod:`~gripwalk.plan.trajectory`: paths of polynomial segments in time;
- :mod:`~gripwalk.plan.swings`: the swings by name and of free shape, and the base path;
- :mod:`~gripwalk.plan.crawl`: the crawl planner's walk plan (:class:`CrawlPlanner`);
- :mod:`~gripwalk.plan.sway`: the crawl's sway that keeps the centre of pressure over
  its grippers; :mod:`~gripwalk.plan.pace`: the period its grippers can carry;
- :mod:`~gripwalk.plan.free_gait`: a free gait on sparse graspable rock.

(Until gripwalk 0.2, ``gripwalk.plan`` was the crawl planner's module; it is
:mod:`gripwalk.plan.crawl` now, and its names read here warn.)
"""

from typing import Any

from gripwalk.moved import folder_attribute


def __getattr__(name: str) -> Any:
    return folder_attribute(__name__, name)
