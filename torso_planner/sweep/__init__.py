"""The resumable sweep engine behind ``torso bench``: specs, local pool and Dask runners, records, OMPL benchmark logs, figures."""
