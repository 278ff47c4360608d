"""Every file pifuzz writes or reads: typed Parquet with a header, written atomically, never pickle."""
