"""What a run gives back: results and their files, stability margins, output files.

- :mod:`~gripwalk.analysis.results`, :mod:`~gripwalk.analysis.result_codec`: a
  run's result and its file format;
- :mod:`~gripwalk.analysis.stability`: the stability margins of a stance;
- :mod:`~gripwalk.analysis.outputs`: output files checked before any work.
"""
