"""What people read: the Markdown report (``report``) and its figures (``plots``), the
suite's findings in sentences (``findings``), the Rerun recording (``rerun_log``) and its
viewer (``viewer``), drawn in one style per simulator (``styles``), lengths in words
(``formatting``)."""
