"""The thesis' EEG tables, each a function from the table scripts' options
(:func:`eegnets.tables.table_parser`) to :class:`bcirun.cli.RunOutputs`: chapter 2
(Tables 2.4, 2.5, 2.10-2.13), chapter 3 (Tables 3.1-3.4), Table 4.1 / 4.3, the signal
validation of 2.6 (Tables 2.6-2.9) and the CSP + CNN against the reference decoders."""
