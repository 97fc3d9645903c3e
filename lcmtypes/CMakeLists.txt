# Generated LCM types live here (telemetry issue).
