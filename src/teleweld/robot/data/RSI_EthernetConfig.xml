<ROOT>
   <CONFIG>
      <IP_NUMBER>127.0.0.1</IP_NUMBER>   <!-- IP number of the external system (teleweld) -->
      <PORT>49152</PORT>                 <!-- UDP port of the external system -->
      <SENTYPE>Teleweld</SENTYPE>        <!-- the name sent back in <Sen Type=""> -->
      <ONLYSEND>FALSE</ONLYSEND>         <!-- TRUE: the robot expects no answers -->
   </CONFIG>
   <!-- RSI data: TYPE = "BOOL", "STRING", "LONG", "DOUBLE" -->
   <!-- INDX = "INTERNAL": values the controller fills in itself (needed by DEF_...) -->
   <!-- INDX = "n": input/output channel n of the ETHERNET object (at most 64) -->
   <!-- HOLDON = "1": keep the last value when a reply lacks the element -->
   <!-- DEF_Delay counts the late replies and sends the count to the external system -->
   <!-- DEF_Tech: .C = advance run, .T = main run; .C1 = advance-run function generator 1 -->

   <SEND>
      <ELEMENTS>
         <ELEMENT TAG="DEF_RIst" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_RSol" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_AIPos" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_ASPos" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_Delay" TYPE="LONG" INDX="INTERNAL" />
         <ELEMENT TAG="DEF_Tech.C1" TYPE="DOUBLE" INDX="INTERNAL" />
         <ELEMENT TAG="DiL" TYPE="LONG" INDX="1" />
         <ELEMENT TAG="Digout.o1" TYPE="BOOL" INDX="2" />
         <ELEMENT TAG="Digout.o2" TYPE="BOOL" INDX="3" />
         <ELEMENT TAG="Digout.o3" TYPE="BOOL" INDX="4" />
      </ELEMENTS>
   </SEND>
   <RECEIVE>
      <ELEMENTS>
         <ELEMENT TAG="DEF_EStr" TYPE="STRING" INDX="INTERNAL" />
         <ELEMENT TAG="RKorr.X" TYPE="DOUBLE" INDX="1" HOLDON="1" />
         <ELEMENT TAG="RKorr.Y" TYPE="DOUBLE" INDX="2" HOLDON="1" />
         <ELEMENT TAG="RKorr.Z" TYPE="DOUBLE" INDX="3" HOLDON="1" />
         <ELEMENT TAG="RKorr.A" TYPE="DOUBLE" INDX="4" HOLDON="1" />
         <ELEMENT TAG="RKorr.B" TYPE="DOUBLE" INDX="5" HOLDON="1" />
         <ELEMENT TAG="RKorr.C" TYPE="DOUBLE" INDX="6" HOLDON="1" />
         <ELEMENT TAG="DiO" TYPE="LONG" INDX="7" HOLDON="1" />
         <ELEMENT TAG="Tech.T21" TYPE="DOUBLE" INDX="8" HOLDON="0" />
      </ELEMENTS>
   </RECEIVE>
</ROOT>
