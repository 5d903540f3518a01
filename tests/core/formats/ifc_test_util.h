#pragma once
// Small IFC files for the import tests: a project with units, one IfcReinforcingBar whose body
// is `body` (entities #100 and up, the swept disk must be #100 unless `items` says otherwise).

#include <string>

namespace rebarcell::formats::testing {

struct MiniIfc {
  std::string schema = "IFC4";
  // Unit entities #10..#19 and the assignment #20 (default: millimetre, degree).
  std::string units =
      "#10=IFCSIUNIT(*,.LENGTHUNIT.,.MILLI.,.METRE.);\n"
      "#11=IFCSIUNIT(*,.PLANEANGLEUNIT.,$,.RADIAN.);\n"
      "#12=IFCMEASUREWITHUNIT(IFCPLANEANGLEMEASURE(0.0174532925199433),#11);\n"
      "#13=IFCDIMENSIONALEXPONENTS(0,0,0,0,0,0,0);\n"
      "#14=IFCCONVERSIONBASEDUNIT(#13,.PLANEANGLEUNIT.,'DEGREE',#12);\n"
      "#20=IFCUNITASSIGNMENT((#10,#14));\n";
  // Placement of the bar (#30 must be an IfcLocalPlacement).
  std::string placement =
      "#31=IFCCARTESIANPOINT((0.,0.,0.));\n"
      "#32=IFCAXIS2PLACEMENT3D(#31,$,$);\n"
      "#30=IFCLOCALPLACEMENT($,#32);\n";
  std::string body;
  std::string items = "#100";
  std::string bar_attributes = "$,12.,113.1,$,.MAIN.,$";  // SteelGrade .. BarSurface

  std::string Text() const {
    return "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('test'),'2;1');\n"
           "FILE_NAME('t.ifc','2024-01-01T00:00:00',(''),(''),'test','rebarcell test','');\n"
           "FILE_SCHEMA(('" + schema + "'));\nENDSEC;\nDATA;\n" + units +
           "#1=IFCPROJECT('p',$,'P',$,$,$,$,$,#20);\n" + placement + body +
           "#40=IFCSHAPEREPRESENTATION($,'Body','AdvancedSweptSolid',(" + items + "));\n"
           "#41=IFCPRODUCTDEFINITIONSHAPE($,$,(#40));\n"
           "#50=IFCREINFORCINGBAR('g',$,'bar',$,$,#30,#41,'T1'," + bar_attributes + ");\n"
           "ENDSEC;\nEND-ISO-10303-21;\n";
  }
};

}  // namespace rebarcell::formats::testing
