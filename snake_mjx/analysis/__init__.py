"""Reading results: the statistics that decide a comparison of two conditions from their runs
(`stats`)."""
