// Front-to-back compositing with opacity correction for the step length (Engel et al.,
// Real-Time Volume Graphics, eq. 1.13): alpha' = 1 - (1 - alpha)^(step / refStep).
float correctedAlpha = 1.0 - pow(1.0 - clamp(sampleAlpha, 0.0, 1.0), alphaExponent); // alphaExponent = step / refStep
accum.rgb += (1.0 - accum.a) * correctedAlpha * sampleRgb;
accum.a += (1.0 - accum.a) * correctedAlpha;
